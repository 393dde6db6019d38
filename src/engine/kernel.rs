//! The pair kernel of the paper's contact law, vectorised across candidate
//! pairs.
//!
//! [`pairs_hertz_mindlin`] evaluates a chunk of candidate pairs `L` at a
//! time as lane arrays (`[f64; L]`) that the compiler maps onto SIMD
//! registers, with branches (touching or not, the no-attraction clamp, the
//! Coulomb cap, the spring rotation's special cases) turned into per-lane
//! selects. The law ([`Batch::compute`]) is compiled three times, for
//! AVX-512 (8-lane vectors), AVX2 (4-lane vectors) and the baseline (2
//! lanes, SSE2 on x86-64), from one source, and the path is chosen at run
//! time from the CPU's features ([`KernelPath`]).
//!
//! Each chunk runs in two passes: pass 1 tests every candidate's distance
//! and ends the contacts that do not touch, without a branch on the
//! outcome; pass 2 evaluates the touching pairs, `L` at a time. Pass 1
//! reads only what the test needs: a 12-byte [`Pair`] (the two indices and
//! the code of j's periodic image), two positions and two radii; the law's
//! coefficients live in a second array that only pass 2, for the touching
//! pairs, reads.
//!
//! On AVX2 (and AVX-512) the data movement around the law is written with
//! `std::arch` intrinsics: pass 1 ([`pass1_avx2`]) tests 4 candidates at a
//! time from each grain's position and radius packed into one 32-byte
//! record ([`Packed`], copied at each evaluation), and turns the 4-bit
//! outcome into the hit list and the output slots through small tables and
//! into the springs' clearing masks by permutes; pass 2 loads each lane's
//! inputs as 256-bit vectors and transposes them into the lane arrays
//! ([`Batch::load_packed`]), and writes full batches' outputs back the same
//! way ([`Batch::store_out`]). These only move bits (loads, stores,
//! shuffles, bit masks) or perform the scalar kernel's own additions and
//! subtractions in its order; the law itself ([`Batch::compute`]) is the
//! same source on every path. The other paths run [`pass1_blocks`] and
//! [`Batch::load`], the same steps written as plain loops.
//!
//! **The same bits on every path.** Every lane performs the IEEE operations
//! of the scalar kernel (`engine::forces`, written with glam) in the same
//! order: the same products and sums with the same grouping (`dot` is
//! `(x x' + y y') + z z'`), `sqrt` and division (correctly rounded on every
//! path), no fused multiply-add (Rust never contracts `a * b + c`). A lane
//! that takes the other side of a branch computes values that are then
//! discarded. So a run gives identical outputs on any path and any CPU;
//! `tests/engine.rs` forces each path and compares the bits, and the golden
//! hashes are those of every path (`BEDLOAD_KERNEL=scalar cargo test
//! --release --test golden` passes as the default does).
//!
//! The one exception is a NaN's sign and payload: x86 takes a NaN result's
//! bits from one of two NaN operands, and the compiler may order operands
//! differently on different paths (a review's randomised test found NaNs
//! of either sign from the AVX2 and the SSE2 builds of the same law). A
//! NaN in a run is a blow-up, which the stepper stops with a diagnosis, so
//! no output of a finished run depends on it; a NaN distance counts as
//! apart on every path.

use crate::engine::forces::{Kinematics, PairOut, Rk4Hist, SpringMode};
use crate::engine::neighbor::{Pair, Pairs, IMAGES};
use crate::laws::contact::PairCoeffs;
use glam::DVec3;
use rayon::prelude::*;

/// A grain's position (m) and radius (m) in one 32-byte aligned record,
/// `[x, y, z, r]`, or a periodic image's shift `[sx, sy, sz, 0]` (m): what
/// the AVX2 path loads with one instruction per grain.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct P4(pub [f64; 4]);

impl P4 {
    /// The shifts of the periodic images, with a zero fourth component.
    pub(crate) fn images(images: &[DVec3; IMAGES]) -> [P4; IMAGES] {
        images.map(|s| P4([s.x, s.y, s.z, 0.0]))
    }
}

/// The grains' positions and radii as [`P4`] records, copied at each force
/// evaluation (a scratch of the stepper, 32 bytes per grain).
#[derive(Debug, Clone, Default)]
pub(crate) struct Packed {
    /// Position and radius.
    pub pos: Vec<P4>,
    /// Whether `pos` already holds the positions of the next force
    /// evaluation: set by the Verlet drift, which writes them as it moves
    /// the grains, cleared by a rebuild (which wraps positions into the
    /// box) and by the evaluation that uses them.
    pub fresh: bool,
}

impl Packed {
    /// Copy the grains' positions and radii unless `fresh` (the drift did;
    /// see [`Packed::fresh`]).
    pub(crate) fn fill_unless(&mut self, fresh: bool, k: &Kinematics) {
        if !(fresh && self.pos.len() == k.pos.len()) {
            self.fill(k);
        }
    }

    /// Copy the grains' positions and radii.
    pub(crate) fn fill(&mut self, k: &Kinematics) {
        let n = k.pos.len();
        assert!(k.radius.len() == n);
        self.pos.resize(n, P4::default());
        self.pos
            .par_iter_mut()
            .zip(k.pos.par_iter().zip(k.radius.par_iter()))
            .with_min_len(4096)
            .for_each(|(o, (x, &r))| *o = P4([x.x, x.y, x.z, r]));
    }
}

/// Which compiled version of the vectorised pair kernel runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// The scalar kernel of `engine::forces` (every contact law).
    Scalar,
    /// Batches of 2 pairs, the baseline instruction set.
    Portable,
    /// Batches of 16 pairs on 4-lane vectors, AVX2.
    Avx2,
    /// Batches of 16 pairs on 8-lane vectors, AVX-512F (the law; pass 1
    /// and pass 2's loads and stores are the AVX2 path's, so it needs AVX2
    /// too).
    Avx512,
}

impl KernelPath {
    /// Every path.
    pub const ALL: [KernelPath; 4] = [
        KernelPath::Avx512,
        KernelPath::Avx2,
        KernelPath::Portable,
        KernelPath::Scalar,
    ];

    /// The paths chosen by default, in order of preference: AVX2, then
    /// AVX-512, then the scalar kernel. Until 2026-12-24 the AVX-512 path
    /// was hand-written with gather and scatter instructions at the offsets
    /// of the old 64-byte pair record, and came first on Intel CPUs, where
    /// it was measured faster (an Intel Xeon: 0.88-0.92x the scalar
    /// kernel's CPU time against AVX2's 0.93-1.02x), and second on AMD's
    /// (Zen 4: 0.69x AVX2's speed; Zen 5: within the VM's noise of it).
    /// With the 12-byte record it is the shared lane code compiled for
    /// AVX-512 (since the AVX2 data movement, with the AVX2 path's pass 1,
    /// loads and stores), not yet measured on a CPU that has AVX-512, so the path
    /// measured on every CPU so far comes first (docs/performance.md,
    /// "The pair record of 12 bytes"). Every path gives the same bits, so
    /// the order changes only the speed; `BEDLOAD_KERNEL=avx512` forces it.
    const PREFERRED: [KernelPath; 3] = [KernelPath::Avx2, KernelPath::Avx512, KernelPath::Scalar];

    /// Whether this CPU can run the path.
    pub fn available(self) -> bool {
        match self {
            KernelPath::Scalar | KernelPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The preferred path this CPU can run ([`Self::PREFERRED`]);
    /// `BEDLOAD_KERNEL=scalar|portable|avx2|avx512` forces one (if
    /// available).
    pub fn detect() -> KernelPath {
        if let Ok(v) = std::env::var("BEDLOAD_KERNEL") {
            if let Some(p) = KernelPath::ALL.into_iter().find(|p| p.name() == v) {
                if p.available() {
                    return p;
                }
                tracing::warn!("BEDLOAD_KERNEL={v}: not available on this CPU");
            } else {
                tracing::warn!("BEDLOAD_KERNEL={v}: unknown (scalar, portable, avx2, avx512)");
            }
        }
        KernelPath::PREFERRED
            .into_iter()
            .find(|p| p.available())
            .unwrap_or(KernelPath::Scalar)
    }

    /// Name as in `BEDLOAD_KERNEL`.
    pub fn name(self) -> &'static str {
        match self {
            KernelPath::Scalar => "scalar",
            KernelPath::Portable => "portable",
            KernelPath::Avx2 => "avx2",
            KernelPath::Avx512 => "avx512",
        }
    }
}

/// Parameters of the paper's contact law the kernel needs.
#[derive(Debug, Clone, Copy)]
pub struct HmParams {
    /// Friction coefficient.
    pub mu: f64,
    /// Clamp the normal force at zero.
    pub no_attraction: bool,
}

/// A chunk of pairs: the candidates and their coefficients, and their
/// outputs.
pub(crate) struct Chunk<'a> {
    /// The candidates, their grain indices below a bound checked against
    /// the grain arrays' length once per chunk.
    pub pairs: Pairs<'a>,
    /// The law's coefficients of each pair (read for the touching ones).
    pub coeffs: &'a [PairCoeffs],
    /// The shifts of the periodic images (`NeighborList::images`), m.
    pub images: &'a [DVec3; IMAGES],
    /// The grains' positions and radii as [`P4`] records (read by the AVX2
    /// path).
    pub packed: &'a Packed,
    /// `images` as [`P4`] records ([`P4::images`]).
    pub images4: &'a [P4; IMAGES],
    pub springs: &'a mut [DVec3],
    /// The chunk's part of the output buffer: the touching pairs' outputs,
    /// in the order of pass 1's hits (as long as `pairs`).
    pub out: &'a mut [PairOut],
    /// For each pair, where its output is: `base + h` for the `h`-th
    /// touching pair of the chunk, 0 (a slot of zeros) for a pair apart.
    pub slot: &'a mut [u32],
    /// Index of `out[0]` in the whole output buffer.
    pub base: u32,
    /// `slot` holds the slots of the last evaluation, and what this
    /// evaluation clears for a pair apart is zero for every pair apart at
    /// it: a Verlet evaluation's spring (`Stepper::zero_apart`), a later
    /// RK4 stage's previous tangential velocity (`Stepper::rk_apart`). The
    /// AVX2 pass 1 then clears them only for the pairs that touched at the
    /// last evaluation and no longer do (the others apart are zero
    /// already), the same bits without rewriting every block's. The 2-lane
    /// path ignores it.
    pub prev_slots: bool,
    /// RK4 history (empty for Verlet).
    pub hist: &'a mut [Rk4Hist],
}

/// Evaluate a chunk of pairs with the paper's law on `path` (not
/// [`KernelPath::Scalar`]); returns (touching pairs, largest overlap).
pub(crate) fn pairs_hertz_mindlin(
    path: KernelPath,
    law: HmParams,
    p: &Kinematics,
    c: Chunk,
    mode: SpringMode,
) -> (usize, f64) {
    match path {
        // SAFETY: the CPU has the instruction set (checked here, so that a
        // path set by hand on another CPU falls back instead of faulting)
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 if path.available() => unsafe { run_avx512(law, p, c, mode) },
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 if path.available() => unsafe { run_avx2(law, p, c, mode) },
        _ => run_lanes::<PASS1_BLOCK, 2>(law, p, c, mode),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn run_avx512(
    law: HmParams,
    p: &Kinematics,
    mut c: Chunk,
    mode: SpringMode,
) -> (usize, f64) {
    let mut hits = [0u16; MAX_CHUNK];
    // SAFETY: the caller checked that the CPU has AVX2 and AVX-512F; pass 1
    // and pass 2's loads and stores are the AVX2 path's, its law on 8 lanes
    let nh = unsafe { pass1_avx2(p, &mut c, mode, &mut hits) };
    // SAFETY: as for pass 1
    unsafe { run_lanes_touching::<AVX512_BATCH, true>(law, p, c, mode, &hits[..nh]) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(law: HmParams, p: &Kinematics, mut c: Chunk, mode: SpringMode) -> (usize, f64) {
    let mut hits = [0u16; MAX_CHUNK];
    // SAFETY: the caller checked that the CPU has AVX2
    let nh = unsafe { pass1_avx2(p, &mut c, mode, &mut hits) };
    // SAFETY: as for pass 1
    unsafe { run_lanes_touching::<AVX2_BATCH, true>(law, p, c, mode, &hits[..nh]) }
}

/// Columns `off` and `off + 1` of four rows of f64 in memory: the rows'
/// 128-bit pieces at `off` inserted two by two and unpacked, with no
/// lane-crossing permute.
///
/// # Safety
/// The CPU has AVX2; each pointer reads 2 f64 from `off`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn columns2(r: [*const f64; 4], off: usize) -> [std::arch::x86_64::__m256d; 2] {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract
    unsafe {
        let ld = |q: usize| _mm_loadu_pd(r[q].add(off));
        let r02 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(ld(0)), ld(2));
        let r13 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(ld(1)), ld(3));
        [_mm256_unpacklo_pd(r02, r13), _mm256_unpackhi_pd(r02, r13)]
    }
}

/// The columns of four rows of 3 f64 in memory (a `DVec3` each), as
/// [`columns2`], the third from single loads.
///
/// # Safety
/// The CPU has AVX2; each pointer reads 3 f64.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn columns3(r: [*const f64; 4]) -> [std::arch::x86_64::__m256d; 3] {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract
    unsafe {
        let [x, y] = columns2(r, 0);
        let z = |q: usize| _mm_load_sd(r[q].add(2));
        let z02 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(z(0)), z(2));
        let z13 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(z(1)), z(3));
        [x, y, _mm256_unpacklo_pd(z02, z13)]
    }
}

/// The columns of four rows of 4 f64 in memory, as [`columns2`].
///
/// # Safety
/// The CPU has AVX2; each pointer reads 4 f64.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn columns4(r: [*const f64; 4]) -> [std::arch::x86_64::__m256d; 4] {
    // SAFETY: the caller's contract
    let ([a, b], [c, d]) = unsafe { (columns2(r, 0), columns2(r, 2)) };
    [a, b, c, d]
}

/// Three tables indexed by a 4-bit mask: the prefix counts of its set bits,
/// lane by lane (the number of set bits below each lane), the lanes' masks
/// (all ones where set), and the positions of the set bits in order, as four
/// 16-bit fields.
const fn prefix_tables() -> ([[u32; 4]; 16], [[u32; 4]; 16], [u64; 16]) {
    let mut pre = [[0u32; 4]; 16];
    let mut lanes = [[0u32; 4]; 16];
    // the positions of the set bits, in order, as four 16-bit fields
    let mut compress = [0u64; 16];
    let mut m = 0;
    while m < 16 {
        let (mut n, mut l) = (0u32, 0);
        while l < 4 {
            pre[m][l] = n;
            if m & (1 << l) != 0 {
                lanes[m][l] = u32::MAX;
                compress[m] |= (l as u64) << (16 * n);
                n += 1;
            }
            l += 1;
        }
        m += 1;
    }
    (pre, lanes, compress)
}
const TABLES: ([[u32; 4]; 16], [[u32; 4]; 16], [u64; 16]) = prefix_tables();

/// Rows `[a, b, c, d]` of four 4-vectors into their columns.
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn transpose4(v: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_pd(v[0], v[1]);
    let t1 = _mm256_unpackhi_pd(v[0], v[1]);
    let t2 = _mm256_unpacklo_pd(v[2], v[3]);
    let t3 = _mm256_unpackhi_pd(v[2], v[3]);
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// Pass 1 on AVX2, 4 candidates at a time: the distance test of
/// [`touches`] with its operations and grouping (each grain's position and
/// radius loaded as one [`P4`]; `d = x_i - (x_j + s)`, `(d_x^2 + d_y^2) +
/// d_z^2 < (r_i + r_j)^2` on four candidates at once after a 4 x 4
/// transpose), then what [`pass1_blocks`] does with the outcomes, from a
/// 4-bit mask: the hit list and the slots from tables of prefix counts,
/// the springs of the pairs apart cleared with a bit mask.
///
/// # Safety
/// The CPU has AVX2. (For right results `c.packed` holds the positions and
/// radii of `p`; its length is checked.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pass1_avx2(
    p: &Kinematics,
    c: &mut Chunk,
    mode: SpringMode,
    hits: &mut [u16; MAX_CHUNK],
) -> usize {
    // one loop compiled for Verlet and one for RK4 (whose stages' history
    // the loop keeps too), so that neither carries the other's branches
    // SAFETY: this function's contract
    unsafe {
        if matches!(mode, SpringMode::Verlet(_)) {
            pass1_avx2_for::<false>(p, c, mode, hits)
        } else {
            pass1_avx2_for::<true>(p, c, mode, hits)
        }
    }
}

/// [`pass1_avx2`] for a Verlet evaluation (`RK` false) or an RK4 stage.
///
/// # Safety
/// As for [`pass1_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn pass1_avx2_for<const RK: bool>(
    p: &Kinematics,
    c: &mut Chunk,
    mode: SpringMode,
    hits: &mut [u16; MAX_CHUNK],
) -> usize {
    use std::arch::x86_64::*;
    let Pass1 {
        n,
        rk,
        clears_spring,
        clears_acc,
    } = Pass1::of(c, mode);
    assert!(rk == RK);
    let np = c.packed.pos.len();
    // every pair's grains are below the bound: the records are read
    // without a check each
    assert!(np == p.pos.len() && c.pairs.grains() <= np);
    let grain = c.packed.pos.as_ptr() as *const f64;
    let image = c.images4.as_ptr() as *const f64;
    let (pre, lanes, compress) = &TABLES;
    let mut nh = 0usize;
    let mut k = 0;
    while k + 4 <= n {
        let mut v = [_mm256_setzero_pd(); 4];
        for (q, vq) in v.iter_mut().enumerate() {
            let pr = c.pairs[k + q];
            let (i, j) = (pr.i as usize, pr.j as usize);
            // SAFETY: i, j < c.pairs.grains() <= np (checked above), the
            // records are 32-byte aligned, the image code is masked into
            // the table
            let (a, b, s) = unsafe {
                (
                    _mm256_load_pd(grain.add(4 * i)),
                    _mm256_load_pd(grain.add(4 * j)),
                    _mm256_load_pd(image.add(4 * (pr.image as usize & (IMAGES - 1)))),
                )
            };
            // [dx, dy, dz, r_i + r_j], squared
            let d = _mm256_sub_pd(a, _mm256_add_pd(b, s));
            let w = _mm256_blend_pd::<0b1000>(d, _mm256_add_pd(a, b));
            *vq = _mm256_mul_pd(w, w);
        }
        // SAFETY: the CPU has AVX2 (this function's precondition)
        let [x, y, z, rs2] = unsafe { transpose4(v) };
        let r2 = _mm256_add_pd(_mm256_add_pd(x, y), z);
        let touch = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, rs2);
        let bits = _mm256_movemask_pd(touch) as usize;
        // slots: base + nh + (hits below the lane), 0 for a pair apart
        let slots = _mm_and_si128(
            _mm_add_epi32(
                _mm_set1_epi32((c.base + nh as u32) as i32),
                // SAFETY: a table row is 16 bytes
                unsafe { _mm_loadu_si128(pre[bits].as_ptr() as *const __m128i) },
            ),
            // SAFETY: as above
            unsafe { _mm_loadu_si128(lanes[bits].as_ptr() as *const __m128i) },
        );
        let sl = &mut c.slot[k..k + 4];
        // the pairs that touched at the last evaluation and no longer do
        // (with `prev_slots`; else every pair apart may hold a spring)
        let ended = if c.prev_slots {
            // SAFETY: 4 slots (16 bytes) from k, checked by the slice above
            let old = unsafe { _mm_loadu_si128(sl.as_ptr() as *const __m128i) };
            let apart =
                _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(old, _mm_setzero_si128())));
            !apart & !(bits as i32) & 0xF
        } else {
            0xF
        };
        // SAFETY: 4 slots (16 bytes) from k, checked by the slice above
        unsafe { _mm_storeu_si128(sl.as_mut_ptr() as *mut __m128i, slots) };
        // hits: the indices of the touching ones among k..k + 4, packed
        // (nh <= k, so the four 16-bit entries from nh end by k + 4 <= n)
        let idx = compress[bits].wrapping_add((k as u64).wrapping_mul(0x0001_0001_0001_0001));
        let h = &mut hits[nh..nh + 4];
        // SAFETY: four u16 entries, checked by the slice above
        unsafe { std::ptr::write_unaligned(h.as_mut_ptr() as *mut u64, idx) };
        nh += bits.count_ones() as usize;
        if clears_spring && ended != 0 {
            // the touch mask of each of the 12 components of 4 springs
            let m = _mm256_castpd_si256(touch);
            let masks = [
                _mm256_permute4x64_epi64::<0x40>(m),
                _mm256_permute4x64_epi64::<0xA5>(m),
                _mm256_permute4x64_epi64::<0xFE>(m),
            ];
            let sp = &mut c.springs[k..k + 4];
            let f = sp.as_mut_ptr() as *mut f64;
            for (t, mt) in masks.iter().enumerate() {
                // SAFETY: 12 f64 (4 DVec3) from k, checked by the slice
                unsafe {
                    let q = f.add(4 * t);
                    _mm256_storeu_pd(
                        q,
                        _mm256_and_pd(_mm256_loadu_pd(q), _mm256_castsi256_pd(*mt)),
                    );
                }
            }
        }
        if RK {
            if clears_acc {
                c.hist[k..k + 4].fill(Rk4Hist::default());
            } else {
                // a later stage: the previous tangential velocity of each
                // pair apart is zero (with `prev_slots`, `ended` holds only
                // the pairs that touched at the last stage; else all four)
                let mut clear = ended & !(bits as i32);
                while clear != 0 {
                    c.hist[k + clear.trailing_zeros() as usize].vt_prev = DVec3::ZERO;
                    clear &= clear - 1;
                }
            }
        }
        k += 4;
    }
    while k < n {
        pass1_one(p, c, k, mode, hits, &mut nh);
        k += 1;
    }
    nh
}

/// What pass 1 does in a chunk, its buffers' lengths checked.
struct Pass1 {
    /// Candidates in the chunk.
    n: usize,
    /// RK4 (the chunk has a history per pair).
    rk: bool,
    /// The springs of the pairs apart are cleared (Verlet, RK4's first stage).
    clears_spring: bool,
    /// Every pair's RK4 history starts (RK4's first stage).
    clears_acc: bool,
}

impl Pass1 {
    fn of(c: &Chunk, mode: SpringMode) -> Pass1 {
        let n = c.pairs.len();
        assert!(n <= MAX_CHUNK && c.springs.len() == n && c.out.len() == n && c.slot.len() == n);
        let rk = !matches!(mode, SpringMode::Verlet(_));
        assert!(!rk || c.hist.len() == n);
        Pass1 {
            n,
            rk,
            clears_spring: matches!(mode, SpringMode::Verlet(_) | SpringMode::Rk4First),
            clears_acc: matches!(mode, SpringMode::Rk4First),
        }
    }
}

/// Pass 1 without a branch on the outcome, `L` candidates at a time: the
/// distance test ([`touches`]), then every candidate's index written to
/// `hits` and the count advanced by its outcome, its output slot set
/// ([`Chunk::slot`]: pass 2 writes the touching pairs' outputs one after
/// the other), and the spring and RK4 history of each pair apart cleared
/// with a bit mask, as [`end_contact`] and [`forces::separated`] clear
/// them. Whether a candidate touches is close to a coin toss (45% do), so
/// a branch on it is mispredicted about every other candidate.
///
/// [`forces::separated`]: crate::engine::forces::separated
#[inline(always)]
fn pass1_blocks<const L: usize>(
    p: &Kinematics,
    c: &mut Chunk,
    mode: SpringMode,
    hits: &mut [u16; MAX_CHUNK],
) -> usize {
    let Pass1 {
        n,
        rk,
        clears_spring,
        clears_acc,
    } = Pass1::of(c, mode);
    // `v` if the pair touches, +0 if not (the bits of DVec3::ZERO): the
    // mask of `forces::select` with nothing to pick on the other side
    let mask = |v: DVec3, t: bool| {
        let keep = 0u64.wrapping_sub(t as u64);
        let and = |x: f64| f64::from_bits(x.to_bits() & keep);
        DVec3::new(and(v.x), and(v.y), and(v.z))
    };
    let mut nh = 0;
    let mut k = 0;
    while k + L <= n {
        let blk: &[Pair; L] = c.pairs[k..k + L].try_into().unwrap();
        let mut touch = [false; L];
        for (t, pr) in touch.iter_mut().zip(blk) {
            *t = touches(p, c.images, pr);
        }
        let slots: &mut [u32; L] = (&mut c.slot[k..k + L]).try_into().unwrap();
        for (l, &t) in touch.iter().enumerate() {
            hits[nh] = (k + l) as u16;
            slots[l] = (c.base + nh as u32) & 0u32.wrapping_sub(t as u32);
            nh += t as usize;
        }
        if clears_acc {
            // RK4's first stage starts every contact's history: zeros
            // written without reading the old ones (pass 2 records the
            // touching pairs' over them)
            c.hist[k..k + L].fill(Rk4Hist::default());
        }
        for (l, &t) in touch.iter().enumerate() {
            if clears_spring {
                let s = &mut c.springs[k + l];
                *s = mask(*s, t);
            }
            if rk && !clears_acc {
                let h = &mut c.hist[k + l];
                h.vt_prev = mask(h.vt_prev, t);
            }
        }
        k += L;
    }
    while k < n {
        pass1_one(p, c, k, mode, hits, &mut nh);
        k += 1;
    }
    nh
}

/// Lane arrays of one batch: the inputs gathered from the particles and
/// the pair list, then the outputs.
struct Batch<const L: usize> {
    d: [[f64; L]; 3],
    vij: [[f64; L]; 3],
    oi: [[f64; L]; 3],
    oj: [[f64; L]; 3],
    ri: [f64; L],
    rj: [f64; L],
    kn: [f64; L],
    kt: [f64; L],
    en: [f64; L],
    et: [f64; L],
    spring: [[f64; L]; 3],
    prev: [[f64; L]; 3],
    // intermediates of `compute`: the unit normal, the overlap's square
    // and fourth roots, the normal relative velocity; the normal force,
    // the tangential stiffness and damping at this overlap, whether the
    // contact slips and the Coulomb cap's scale
    n: [[f64; L]; 3],
    sqd: [f64; L],
    qd: [f64; L],
    vn: [f64; L],
    fn_mag: [f64; L],
    kt_d: [f64; L],
    et_d: [f64; L],
    slip: [bool; L],
    scale: [f64; L],
    // outputs
    delta: [f64; L],
    force: [[f64; L]; 3],
    lever: [[f64; L]; 3],
    s_out: [[f64; L]; 3],
    vt: [[f64; L]; 3],
}

impl<const L: usize> Batch<L> {
    fn new() -> Self {
        let z = [[0.0; L]; 3];
        Batch {
            d: z,
            vij: z,
            oi: z,
            oj: z,
            ri: [0.0; L],
            rj: [0.0; L],
            kn: [0.0; L],
            kt: [0.0; L],
            en: [0.0; L],
            et: [0.0; L],
            spring: z,
            prev: z,
            n: z,
            sqd: [0.0; L],
            qd: [0.0; L],
            vn: [0.0; L],
            fn_mag: [0.0; L],
            kt_d: [0.0; L],
            et_d: [0.0; L],
            slip: [false; L],
            scale: [0.0; L],
            delta: [0.0; L],
            force: z,
            lever: z,
            s_out: z,
            vt: z,
        }
    }

    /// Gather the lanes from the pairs `idx` of `c` (every index checked
    /// once against the arrays' lengths, so the lane loops run unchecked and
    /// vectorise, with gather instructions where the CPU has them).
    #[inline(always)]
    fn load(&mut self, idx: &[usize; L], c: &Chunk, p: &Kinematics, rk: bool) {
        let n = p.pos.len();
        let ok = p.vel.len() == n && p.omega.len() == n && p.radius.len() == n;
        let np = c.pairs.len();
        let pair_ok = c.springs.len() == np && c.coeffs.len() == np && (!rk || c.hist.len() == np);
        assert!(pair_ok && idx.iter().all(|&k| k < np));
        // SAFETY: every pair index was checked above to be < np, the length
        // of the chunk's pairs, springs and (RK4) history.
        let pair = |l: usize| unsafe { c.pairs.get_unchecked(idx[l]) };
        let (mut ti, mut tj) = ([0usize; L], [0usize; L]);
        for l in 0..L {
            (ti[l], tj[l]) = (pair(l).i as usize, pair(l).j as usize);
        }
        assert!(ok && ti.iter().chain(&tj).all(|&i| i < n));
        // SAFETY: every particle index was checked above to be < n, the
        // length of each particle array.
        let at = |a: &[DVec3], i: usize| unsafe { *a.get_unchecked(i) };
        for l in 0..L {
            let sh = pair(l).shift(c.images);
            let (pi, pj) = (at(p.pos, ti[l]), at(p.pos, tj[l]));
            self.d[0][l] = pi.x - (pj.x + sh.x);
            self.d[1][l] = pi.y - (pj.y + sh.y);
            self.d[2][l] = pi.z - (pj.z + sh.z);
        }
        for l in 0..L {
            let (vi, vj) = (at(p.vel, ti[l]), at(p.vel, tj[l]));
            self.vij[0][l] = vi.x - vj.x;
            self.vij[1][l] = vi.y - vj.y;
            self.vij[2][l] = vi.z - vj.z;
        }
        for l in 0..L {
            let (oi, oj) = (at(p.omega, ti[l]), at(p.omega, tj[l]));
            self.oi[0][l] = oi.x;
            self.oi[1][l] = oi.y;
            self.oi[2][l] = oi.z;
            self.oj[0][l] = oj.x;
            self.oj[1][l] = oj.y;
            self.oj[2][l] = oj.z;
        }
        for l in 0..L {
            // SAFETY: as above
            self.ri[l] = unsafe { *p.radius.get_unchecked(ti[l]) };
            self.rj[l] = unsafe { *p.radius.get_unchecked(tj[l]) };
            // SAFETY: as for the pairs (the coefficients have their length)
            let co = unsafe { c.coeffs.get_unchecked(idx[l]) };
            self.kn[l] = co.kn;
            self.kt[l] = co.kt;
            self.en[l] = co.en;
            self.et[l] = co.et;
            // SAFETY: as for the pairs
            let s = at(c.springs, idx[l]);
            self.spring[0][l] = s.x;
            self.spring[1][l] = s.y;
            self.spring[2][l] = s.z;
        }
        if rk {
            self.load_prev(idx, c);
        }
    }

    /// RK4: each lane's previous-stage tangential velocity.
    #[inline(always)]
    fn load_prev(&mut self, idx: &[usize; L], c: &Chunk) {
        let np = c.pairs.len();
        assert!(c.hist.len() == np && idx.iter().all(|&k| k < np));
        for (l, &k) in idx.iter().enumerate() {
            // SAFETY: k < np, the history's length (checked above)
            let q = unsafe { c.hist.get_unchecked(k) }.vt_prev;
            self.prev[0][l] = q.x;
            self.prev[1][l] = q.y;
            self.prev[2][l] = q.z;
        }
    }

    /// [`Self::load`] on AVX2, four lanes at a time: each grain's position
    /// and radius (one 256-bit load of a [`P4`] of [`Packed`]), velocity and
    /// spin (128 + 64 bits each), each pair's coefficients (256 bits) and
    /// spring (128 + 64 bits), transposed into the lanes. The same values: the copies, `d = x_i - (x_j + s)`
    /// and `v_i - v_j` component by component.
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn load_packed(&mut self, idx: &[usize; L], c: &Chunk, p: &Kinematics, rk: bool) {
        use std::arch::x86_64::*;
        assert!(L.is_multiple_of(4));
        let pk = c.packed;
        let n = pk.pos.len();
        let np = c.pairs.len();
        let pair_ok = c.springs.len() == np && c.coeffs.len() == np && (!rk || c.hist.len() == np);
        assert!(pair_ok && idx.iter().all(|&k| k < np));
        // every pair's grains are below the bound (so each lane's i and j
        // are < n without a check each)
        let ok = p.vel.len() == n && p.omega.len() == n && c.pairs.grains() <= n;
        assert!(ok);
        let (xp, vp, wp) = (
            pk.pos.as_ptr() as *const f64,
            p.vel.as_ptr() as *const f64,
            p.omega.as_ptr() as *const f64,
        );
        // a DVec3 (3 f64) as [x, y, z, 0], read as 2 + 1
        let ld3 = |a: *const f64| {
            _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(a)),
                _mm_load_sd(a.add(2)),
            )
        };
        let img = c.images4.as_ptr() as *const f64;
        for g in 0..L / 4 {
            let z = _mm256_setzero_pd();
            let (mut dr, mut vr) = ([z; 4], [z; 4]);
            let nul = std::ptr::null::<f64>();
            let (mut oi, mut oj, mut co, mut sp) = ([nul; 4], [nul; 4], [nul; 4], [nul; 4]);
            for q in 0..4 {
                let k = idx[4 * g + q];
                // SAFETY: k < np (checked above), the length of the pairs,
                // coefficients and springs; i, j < c.pairs.grains() <= n
                // (checked above); the
                // records are 32-byte aligned; the image code is masked
                // into the table; a spring is 3 f64, read as 2 + 1
                unsafe {
                    let pr = *c.pairs.get_unchecked(k);
                    let (i, j) = (pr.i as usize, pr.j as usize);
                    let a = _mm256_load_pd(xp.add(4 * i));
                    let b = _mm256_load_pd(xp.add(4 * j));
                    let s = _mm256_load_pd(img.add(4 * (pr.image as usize & (IMAGES - 1))));
                    // [dx, dy, dz, r_i] and [vx, vy, vz, r_j]
                    dr[q] = _mm256_blend_pd::<0b1000>(_mm256_sub_pd(a, _mm256_add_pd(b, s)), a);
                    let vv = _mm256_sub_pd(ld3(vp.add(3 * i)), ld3(vp.add(3 * j)));
                    vr[q] = _mm256_blend_pd::<0b1000>(vv, b);
                    oi[q] = wp.add(3 * i);
                    oj[q] = wp.add(3 * j);
                    co[q] = c.coeffs.as_ptr().add(k) as *const f64;
                    sp[q] = c.springs.as_ptr().add(k) as *const f64;
                }
            }
            let o = 4 * g;
            // SAFETY: o + 4 <= L, the length of every lane array
            unsafe {
                let st =
                    |dst: &mut [f64; L], v: __m256d| _mm256_storeu_pd(dst.as_mut_ptr().add(o), v);
                let [x, y, z, r] = transpose4(dr);
                st(&mut self.d[0], x);
                st(&mut self.d[1], y);
                st(&mut self.d[2], z);
                st(&mut self.ri, r);
                let [x, y, z, r] = transpose4(vr);
                st(&mut self.vij[0], x);
                st(&mut self.vij[1], y);
                st(&mut self.vij[2], z);
                st(&mut self.rj, r);
                let [x, y, z] = columns3(oi);
                st(&mut self.oi[0], x);
                st(&mut self.oi[1], y);
                st(&mut self.oi[2], z);
                let [x, y, z] = columns3(oj);
                st(&mut self.oj[0], x);
                st(&mut self.oj[1], y);
                st(&mut self.oj[2], z);
                let [kn, kt, en, et] = columns4(co);
                st(&mut self.kn, kn);
                st(&mut self.kt, kt);
                st(&mut self.en, en);
                st(&mut self.et, et);
                let [x, y, z] = columns3(sp);
                st(&mut self.spring[0], x);
                st(&mut self.spring[1], y);
                st(&mut self.spring[2], z);
            }
        }
        if rk {
            self.load_prev(idx, c);
        }
    }

    /// Every lane's force and lever into `out` (one [`PairOut`] per lane),
    /// four lanes at a time: the lane arrays transposed back into records.
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn store_out(&self, out: &mut [PairOut]) {
        use std::arch::x86_64::*;
        assert!(L.is_multiple_of(4) && out.len() == L);
        let o = out.as_mut_ptr() as *mut f64;
        for g in 0..L / 4 {
            // SAFETY: lanes 4g..4g + 4 of each array (4g + 4 <= L), and the
            // records 4g..4g + 4 of `out` (L records, 6 f64 each)
            unsafe {
                let ld = |a: &[f64; L]| _mm256_loadu_pd(a.as_ptr().add(4 * g));
                // rows [fx, fy, fz, cx] and [cy, cz] of the four lanes
                let [r0, r1, r2, r3] = transpose4([
                    ld(&self.force[0]),
                    ld(&self.force[1]),
                    ld(&self.force[2]),
                    ld(&self.lever[0]),
                ]);
                let (cy, cz) = (ld(&self.lever[1]), ld(&self.lever[2]));
                let lo = _mm256_unpacklo_pd(cy, cz); // lanes 0 and 2
                let hi = _mm256_unpackhi_pd(cy, cz); // lanes 1 and 3
                let q = o.add(24 * g);
                _mm256_storeu_pd(q, r0);
                _mm_storeu_pd(q.add(4), _mm256_castpd256_pd128(lo));
                _mm256_storeu_pd(q.add(6), r1);
                _mm_storeu_pd(q.add(10), _mm256_castpd256_pd128(hi));
                _mm256_storeu_pd(q.add(12), r2);
                _mm_storeu_pd(q.add(16), _mm256_extractf128_pd::<1>(lo));
                _mm256_storeu_pd(q.add(18), r3);
                _mm_storeu_pd(q.add(22), _mm256_extractf128_pd::<1>(hi));
            }
        }
    }

    /// The contact of every lane: the operations of the scalar kernel, in
    /// its order, with its branches as selects.
    ///
    /// Written as four loops over the lanes (the geometry; the relative
    /// velocity and the spring's rotation; the law's forces and the
    /// Coulomb cap's scale; the cap where a contact slips), their
    /// intermediates kept in the batch: a lane's operations and their
    /// order are those of one loop, but each loop's body is short enough
    /// for the CPU to run
    /// the iterations of several 4-lane vectors at once, so that the
    /// latencies of the square roots and divisions on one lane's chain
    /// overlap with the others' (one loop's body, about 230 instructions
    /// per vector, kept the chains of successive vectors apart).
    #[inline(always)]
    fn compute(&mut self, law: HmParams, mode: SpringMode) {
        // the geometry: the normal, the overlap and its roots
        for l in 0..L {
            let (dx, dy, dz) = (self.d[0][l], self.d[1][l], self.d[2][l]);
            let rs = self.ri[l] + self.rj[l];
            let r2 = (dx * dx) + (dy * dy) + (dz * dz);
            let dist = r2.sqrt();
            let inv = 1.0 / dist;
            self.n[0][l] = dx * inv;
            self.n[1][l] = dy * inv;
            self.n[2][l] = dz * inv;
            let delta = rs - dist;
            self.delta[l] = delta;
            let sqd = delta.sqrt();
            self.sqd[l] = sqd;
            self.qd[l] = sqd.sqrt();
        }
        // the relative velocity at the contact and the spring, rotated
        // into the tangent plane and (Verlet) advanced
        for l in 0..L {
            let (ri, rj) = (self.ri[l], self.rj[l]);
            let (nx, ny, nz) = (self.n[0][l], self.n[1][l], self.n[2][l]);
            let wx = ri * self.oi[0][l] + rj * self.oj[0][l];
            let wy = ri * self.oi[1][l] + rj * self.oj[1][l];
            let wz = ri * self.oi[2][l] + rj * self.oj[2][l];
            let vx = self.vij[0][l] - (wy * nz - ny * wz);
            let vy = self.vij[1][l] - (wz * nx - nz * wx);
            let vz = self.vij[2][l] - (wx * ny - nx * wy);
            let vn = (vx * nx) + (vy * ny) + (vz * nz);
            self.vn[l] = vn;
            let (tx, ty, tz) = (vx - vn * nx, vy - vn * ny, vz - vn * nz);
            self.vt[0][l] = tx;
            self.vt[1][l] = ty;
            self.vt[2][l] = tz;
            // the spring as the integrator asks, rotated into the plane
            let (mut sx, mut sy, mut sz) =
                (self.spring[0][l], self.spring[1][l], self.spring[2][l]);
            if let SpringMode::Rk4Stage(hh, _) = mode {
                sx += hh * self.prev[0][l];
                sy += hh * self.prev[1][l];
                sz += hh * self.prev[2][l];
            }
            let l2 = (sx * sx) + (sy * sy) + (sz * sz);
            let sd = (sx * nx) + (sy * ny) + (sz * nz);
            let (px, py, pz) = (sx - sd * nx, sy - sd * ny, sz - sd * nz);
            let p2 = (px * px) + (py * py) + (pz * pz);
            let f = (l2 / p2).sqrt();
            let keep = l2 == 0.0;
            let flat = p2 == 0.0;
            let rot = |s: f64, p: f64| {
                if keep {
                    s
                } else if flat {
                    0.0
                } else {
                    p * f
                }
            };
            let (mut ix, mut iy, mut iz) = (rot(sx, px), rot(sy, py), rot(sz, pz));
            if let SpringMode::Verlet(dt) = mode {
                ix += dt * tx;
                iy += dt * ty;
                iz += dt * tz;
            }
            self.s_out[0][l] = ix;
            self.s_out[1][l] = iy;
            self.s_out[2][l] = iz;
        }
        // the law (laws::contact::HertzMindlin): the forces and the
        // Coulomb cap's scale
        for l in 0..L {
            let (tx, ty, tz) = (self.vt[0][l], self.vt[1][l], self.vt[2][l]);
            let (ix, iy, iz) = (self.s_out[0][l], self.s_out[1][l], self.s_out[2][l]);
            let (delta, sqd, qd, vn) = (self.delta[l], self.sqd[l], self.qd[l], self.vn[l]);
            let mut fn_mag = self.kn[l] * delta * sqd - self.en[l] * qd * vn;
            if law.no_attraction && fn_mag < 0.0 {
                fn_mag = 0.0;
            }
            let kt = self.kt[l] * sqd;
            let et = self.et[l] * qd;
            self.fn_mag[l] = fn_mag;
            self.kt_d[l] = kt;
            self.et_d[l] = et;
            let fx = -kt * ix - et * tx;
            let fy = -kt * iy - et * ty;
            let fz = -kt * iz - et * tz;
            self.force[0][l] = fx;
            self.force[1][l] = fy;
            self.force[2][l] = fz;
            let cap = law.mu * fn_mag.abs();
            let ft2 = (fx * fx) + (fy * fy) + (fz * fz);
            self.slip[l] = ft2 > cap * cap;
            self.scale[l] = cap / ft2.sqrt();
        }
        // the cap where the contact slips (the spring set back to the
        // capped force), and the outputs
        for l in 0..L {
            let (nx, ny, nz) = (self.n[0][l], self.n[1][l], self.n[2][l]);
            let (tx, ty, tz) = (self.vt[0][l], self.vt[1][l], self.vt[2][l]);
            let (mut ix, mut iy, mut iz) = (self.s_out[0][l], self.s_out[1][l], self.s_out[2][l]);
            let (mut fx, mut fy, mut fz) = (self.force[0][l], self.force[1][l], self.force[2][l]);
            let (fn_mag, kt, et) = (self.fn_mag[l], self.kt_d[l], self.et_d[l]);
            let (slip, scale) = (self.slip[l], self.scale[l]);
            let (cx, cy, cz) = (fx * scale, fy * scale, fz * scale);
            let (ox, oy, oz) = (
                -(cx + et * tx) / kt,
                -(cy + et * ty) / kt,
                -(cz + et * tz) / kt,
            );
            if slip {
                (fx, fy, fz) = (cx, cy, cz);
                (ix, iy, iz) = (ox, oy, oz);
            }
            self.s_out[0][l] = ix;
            self.s_out[1][l] = iy;
            self.s_out[2][l] = iz;
            self.force[0][l] = fn_mag * nx + fx;
            self.force[1][l] = fn_mag * ny + fy;
            self.force[2][l] = fn_mag * nz + fz;
            self.lever[0][l] = fy * nz - ny * fz;
            self.lever[1][l] = fz * nx - nz * fx;
            self.lever[2][l] = fx * ny - nx * fy;
        }
    }

    #[inline(always)]
    fn v(a: &[[f64; L]; 3], l: usize) -> DVec3 {
        DVec3::new(a[0][l], a[1][l], a[2][l])
    }
}

/// Candidates per block of pass 1 on the 2-lane path (the AVX2 pass 1 takes
/// 4 at a time), and pairs per batch of pass 2 on the AVX2 path (four independent chains of 4-lane
/// instructions, so that the latencies of the square roots and divisions
/// overlap): chosen by measurement, docs/performance.md.
const PASS1_BLOCK: usize = 16;
const AVX2_BATCH: usize = 16;
/// Pairs per batch of pass 2 on the AVX-512 path: two chains of 8-lane
/// instructions (not measured: no CPU of the sessions since this path
/// became the shared lane code had AVX-512).
const AVX512_BATCH: usize = 16;
/// Most pairs a chunk may hold.
pub(crate) const MAX_CHUNK: usize = 1024;

#[inline(always)]
fn run_lanes<const B: usize, const L: usize>(
    law: HmParams,
    p: &Kinematics,
    mut c: Chunk,
    mode: SpringMode,
) -> (usize, f64) {
    let mut hits = [0u16; MAX_CHUNK];
    let nh = pass1_blocks::<B>(p, &mut c, mode, &mut hits);
    // SAFETY: without PACKED no AVX2 code runs
    unsafe { run_lanes_touching::<L, false>(law, p, c, mode, &hits[..nh]) }
}

/// Pass 1 for pair `k` of the chunk: whether it touches (then its index is
/// appended to `hits`); if not, its contact ends now.
#[inline(always)]
fn pass1_one(
    p: &Kinematics,
    c: &mut Chunk,
    k: usize,
    mode: SpringMode,
    hits: &mut [u16; MAX_CHUNK],
    nh: &mut usize,
) {
    if touches(p, c.images, &c.pairs[k]) {
        hits[*nh] = k as u16;
        c.slot[k] = c.base + *nh as u32;
        *nh += 1;
    } else {
        end_contact(c, k, mode);
    }
}

/// Whether pair `pr` touches: `|x_i - (x_j + s)|^2 < (r_i + r_j)^2`, the
/// scalar kernel's test with its grouping (pass 1 of the 2-lane path, and
/// of the last `n % 4` candidates of a chunk on AVX2).
#[inline(always)]
fn touches(p: &Kinematics, images: &[DVec3; IMAGES], pr: &Pair) -> bool {
    let (i, j) = (pr.i as usize, pr.j as usize);
    let np = p.pos.len();
    assert!(i < np && j < np && p.radius.len() == np);
    // SAFETY: i, j < np, the length of `pos` and `radius`
    let (xi, xj, ri, rj) = unsafe {
        (
            *p.pos.get_unchecked(i),
            *p.pos.get_unchecked(j),
            *p.radius.get_unchecked(i),
            *p.radius.get_unchecked(j),
        )
    };
    let d = xi - (xj + pr.shift(images));
    let rs = ri + rj;
    d.length_squared() < rs * rs
}

/// Pair `k` of the chunk does not touch: spring and RK4 history end, and
/// its output is the slot of zeros.
#[inline(always)]
fn end_contact(c: &mut Chunk, k: usize, mode: SpringMode) {
    let h = if matches!(mode, SpringMode::Verlet(_)) {
        None
    } else {
        Some(&mut c.hist[k])
    };
    crate::engine::forces::separated(&mut c.springs[k], h, mode);
    c.slot[k] = 0;
}

/// Pass 2 of a chunk: the touching pairs `hits`, `L` at a time.
///
/// # Safety
/// With `PACKED` (the AVX2 loads and stores) the CPU has AVX2. (For right
/// results `c.packed` then holds the positions and radii of `p`.)
#[inline(always)]
unsafe fn run_lanes_touching<const L: usize, const PACKED: bool>(
    law: HmParams,
    p: &Kinematics,
    c: Chunk,
    mode: SpringMode,
    hits: &[u16],
) -> (usize, f64) {
    let rk = !matches!(mode, SpringMode::Verlet(_));
    let nh = hits.len();
    // pass 2 (lanes): the touching pairs
    let mut max_overlap = 0.0f64;
    let mut b = Batch::<L>::new();
    let mut start = 0;
    while start < nh {
        let m = (nh - start).min(L);
        // lanes past the end repeat the last pair and are not stored
        let mut idx = [0usize; L];
        for (l, k) in idx.iter_mut().enumerate() {
            *k = hits[start + l.min(m - 1)] as usize;
        }
        #[cfg(target_arch = "x86_64")]
        if PACKED {
            // SAFETY: with PACKED the CPU has AVX2 (this function's contract)
            unsafe { b.load_packed(&idx, &c, p, rk) };
        } else {
            b.load(&idx, &c, p, rk);
        }
        #[cfg(not(target_arch = "x86_64"))]
        b.load(&idx, &c, p, rk);
        b.compute(law, mode);
        // a full batch's outputs written four lanes at a time (AVX2)
        #[cfg(target_arch = "x86_64")]
        let stored = PACKED && m == L && {
            // SAFETY: as for the loads
            unsafe { b.store_out(&mut c.out[start..start + L]) };
            true
        };
        #[cfg(not(target_arch = "x86_64"))]
        let stored = false;
        for (l, &k) in idx.iter().enumerate().take(m) {
            max_overlap = max_overlap.max(b.delta[l]);
            if let SpringMode::Verlet(_) | SpringMode::Rk4First = mode {
                c.springs[k] = Batch::v(&b.s_out, l);
            }
            if rk {
                c.hist[k].record(mode, Batch::v(&b.vt, l));
            }
            if !stored {
                c.out[start + l] = PairOut {
                    f: Batch::v(&b.force, l),
                    c: Batch::v(&b.lever, l),
                };
            }
        }
        start += L;
    }
    (nh, max_overlap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64: a reproducible stream of test inputs.
    struct Rng(u64);

    impl Rng {
        fn u(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        /// Uniform in [off, off + scale).
        fn f(&mut self, scale: f64, off: f64) -> f64 {
            (self.u() >> 11) as f64 / (1u64 << 53) as f64 * scale + off
        }
        /// As `f`, but now and then a signed zero or the value negated.
        fn odd(&mut self, scale: f64, off: f64) -> f64 {
            let v = self.f(scale, off);
            match self.u() % 40 {
                0 => -0.0,
                1 => 0.0,
                2 => -v,
                _ => v,
            }
        }
        fn v3(&mut self, scale: f64, off: f64) -> DVec3 {
            DVec3::new(
                self.odd(scale, off),
                self.odd(scale, off),
                self.odd(scale, off),
            )
        }
    }

    /// Every bit a chunk's evaluation produces: the touching count, the
    /// largest overlap, the springs, the touching pairs' outputs, the slots
    /// and the RK4 history.
    type Bits = (usize, u64, Vec<u64>, Vec<u64>, Vec<u32>, Vec<u64>);

    fn bits(v: impl IntoIterator<Item = DVec3>) -> Vec<u64> {
        v.into_iter()
            .flat_map(|d| d.to_array().map(f64::to_bits))
            .collect()
    }

    struct Case {
        pos: Vec<DVec3>,
        vel: Vec<DVec3>,
        omega: Vec<DVec3>,
        radius: Vec<f64>,
        fixed: Vec<bool>,
        images: [DVec3; IMAGES],
        pairs: Vec<Pair>,
        coeffs: Vec<PairCoeffs>,
        springs: Vec<DVec3>,
        hist: Vec<Rk4Hist>,
    }

    impl Case {
        fn new(rng: &mut Rng, npairs: usize) -> Case {
            let ng = 2 + (rng.u() % 60) as usize;
            let size = rng.f(1.0, 0.2);
            let mut images = [DVec3::ZERO; IMAGES];
            for im in images.iter_mut().skip(1) {
                *im = DVec3::new(rng.odd(1.0, -0.5), rng.odd(0.3, -0.15), 0.0);
            }
            Case {
                pos: (0..ng).map(|_| rng.v3(size, 0.0)).collect(),
                vel: (0..ng).map(|_| rng.v3(1.0, -0.5)).collect(),
                omega: (0..ng).map(|_| rng.v3(10.0, -5.0)).collect(),
                radius: (0..ng).map(|_| rng.f(0.2, 0.05)).collect(),
                fixed: vec![false; ng],
                images,
                pairs: (0..npairs)
                    .map(|_| Pair {
                        i: (rng.u() % ng as u64) as u32,
                        j: (rng.u() % ng as u64) as u32,
                        // codes past the table's 16 entries too: masked
                        image: if rng.u().is_multiple_of(5) {
                            rng.u() as u32
                        } else {
                            (rng.u() % 16) as u32
                        },
                    })
                    .collect(),
                coeffs: (0..npairs)
                    .map(|_| PairCoeffs {
                        kn: rng.f(1e5, 0.0),
                        kt: rng.f(1e5, 0.0),
                        en: rng.f(1.0, 0.0),
                        et: rng.odd(1.0, 0.0),
                    })
                    .collect(),
                springs: (0..npairs).map(|_| rng.v3(1e-3, -5e-4)).collect(),
                hist: (0..npairs)
                    .map(|_| Rk4Hist {
                        vt_prev: rng.v3(1.0, -0.5),
                        vt_acc: rng.v3(1.0, -0.5),
                    })
                    .collect(),
            }
        }

        fn kinematics(&self) -> Kinematics<'_> {
            Kinematics {
                pos: &self.pos,
                vel: &self.vel,
                omega: &self.omega,
                radius: &self.radius,
                fixed: &self.fixed,
                fluctuation: &[],
            }
        }

        /// The chunk evaluated on `path` (or, for `None`, the 16-lane code
        /// without the AVX2 data movement, as compiled for the baseline).
        fn run(&self, path: Option<KernelPath>, mode: SpringMode) -> Bits {
            let n = self.pairs.len();
            let (springs, hist) = (&self.springs, &self.hist);
            self.run_from(path, mode, springs, hist, &vec![12345u32; n], false)
        }

        /// [`Case::run`] from the springs, RK4 history and slots given,
        /// with [`Chunk::prev_slots`] as given.
        fn run_from(
            &self,
            path: Option<KernelPath>,
            mode: SpringMode,
            springs: &[DVec3],
            hist: &[Rk4Hist],
            slot: &[u32],
            prev_slots: bool,
        ) -> Bits {
            let n = self.pairs.len();
            let (mut springs, mut hist) = (springs.to_vec(), hist.to_vec());
            // outputs and slots start as garbage: every one read is written
            let mut out = vec![
                PairOut {
                    f: DVec3::splat(7.0),
                    c: DVec3::splat(9.0)
                };
                n
            ];
            let mut slot = slot.to_vec();
            let p = self.kinematics();
            let mut packed = Packed::default();
            packed.fill(&p);
            let images4 = P4::images(&self.images);
            let verlet = matches!(mode, SpringMode::Verlet(_));
            let c = Chunk {
                pairs: Pairs::new(&self.pairs, self.pos.len()),
                coeffs: &self.coeffs,
                images: &self.images,
                packed: &packed,
                images4: &images4,
                springs: &mut springs,
                out: &mut out,
                slot: &mut slot,
                base: 77,
                prev_slots,
                hist: if verlet { &mut [] } else { &mut hist },
            };
            let law = HmParams {
                mu: 0.5,
                no_attraction: true,
            };
            let (nh, max) = match path {
                Some(path) => pairs_hertz_mindlin(path, law, &p, c, mode),
                None => run_lanes::<PASS1_BLOCK, AVX2_BATCH>(law, &p, c, mode),
            };
            let outs = out[..nh].iter().flat_map(|o| [o.f, o.c]);
            let hist = hist.iter().flat_map(|h| [h.vt_prev, h.vt_acc]);
            (
                nh,
                max.to_bits(),
                bits(springs),
                bits(outs),
                slot,
                bits(hist),
            )
        }
    }

    /// The vectorised paths this CPU has.
    fn lane_paths() -> Vec<KernelPath> {
        [KernelPath::Avx2, KernelPath::Avx512]
            .into_iter()
            .filter(|p| p.available())
            .collect()
    }

    /// Trial `trial`'s chunk length: every length below `every`, then
    /// random lengths up to the largest chunk.
    fn chunk_len(trial: usize, every: usize, rng: &mut Rng) -> usize {
        if trial < every {
            trial
        } else {
            (rng.u() % (MAX_CHUNK as u64 + 1)) as usize
        }
    }

    /// Every vectorised path available here gives the bits of the 2-lane
    /// path for random chunks of every length from 0 to 79 (the 4-candidate
    /// groups of the AVX2 pass 1 with each tail, full and partial batches)
    /// and up to the largest chunk, in each spring mode, with signed zeros
    /// in the inputs: the hit list, slots, springs, outputs and history.
    #[test]
    fn every_lane_path_gives_the_two_lane_paths_bits_on_random_chunks() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let paths = lane_paths();
        let modes = [
            SpringMode::Verlet(1e-4),
            SpringMode::Rk4First,
            SpringMode::Rk4Stage(5e-5, 2.0),
            SpringMode::Rk4Stage(1e-4, 1.0),
        ];
        let (mut hits, mut candidates) = (0, 0);
        for trial in 0..240 {
            let n = chunk_len(trial, 80, &mut rng);
            let case = Case::new(&mut rng, n);
            for mode in modes {
                let reference = case.run(Some(KernelPath::Portable), mode);
                assert!(
                    reference == case.run(None, mode),
                    "16 lanes, trial {trial}, {n} pairs"
                );
                for &path in &paths {
                    assert!(
                        reference == case.run(Some(path), mode),
                        "{path:?}, trial {trial}, {n} pairs"
                    );
                }
                hits += reference.0;
                candidates += n;
            }
        }
        // neither all apart nor all touching: both sides of every select ran
        assert!(
            hits > candidates / 10 && hits < candidates * 9 / 10,
            "{hits} of {candidates}"
        );
    }

    /// A Verlet evaluation after a Verlet evaluation of the same chunk
    /// (`Chunk::prev_slots`, the springs of the pairs apart zero), and a
    /// later RK4 stage after a stage (the previous tangential velocities
    /// of the pairs apart zero), give the bits of one that clears every
    /// pair apart's, on every path, when grains have moved in between so
    /// that pairs separate, meet and stay in contact.
    #[test]
    fn the_last_slots_clear_the_springs_of_the_contacts_that_ended() {
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let paths = lane_paths();
        let (mut ended, mut kept) = (0, 0);
        let v3 = |c: &[u64]| {
            DVec3::new(
                f64::from_bits(c[0]),
                f64::from_bits(c[1]),
                f64::from_bits(c[2]),
            )
        };
        for trial in 0..240 {
            let mode = if trial % 2 == 0 {
                SpringMode::Verlet(1e-4)
            } else {
                SpringMode::Rk4Stage(5e-5, 2.0)
            };
            let n = chunk_len(trial / 2, 40, &mut rng);
            let mut case = Case::new(&mut rng, n);
            let first = case.run(Some(KernelPath::Portable), mode);
            let slots = first.4.clone();
            let springs: Vec<DVec3> = first.2.chunks(3).map(v3).collect();
            let hist: Vec<Rk4Hist> = if matches!(mode, SpringMode::Verlet(_)) {
                case.hist.clone()
            } else {
                first
                    .5
                    .chunks(6)
                    .map(|c| Rk4Hist {
                        vt_prev: v3(&c[..3]),
                        vt_acc: v3(&c[3..]),
                    })
                    .collect()
            };
            // every grain moved by up to a tenth of the case's radii
            for x in case.pos.iter_mut() {
                *x += rng.v3(0.1, -0.05);
            }
            let reference = case.run_from(
                Some(KernelPath::Portable),
                mode,
                &springs,
                &hist,
                &slots,
                false,
            );
            for &path in &paths {
                assert!(
                    reference == case.run_from(Some(path), mode, &springs, &hist, &slots, true),
                    "{path:?}, {mode:?}, trial {trial}, {n} pairs"
                );
            }
            for (k, &s) in slots.iter().enumerate() {
                let now = reference.4[k];
                ended += (s != 0 && now == 0) as usize;
                kept += (s != 0 && now != 0) as usize;
            }
        }
        // contacts ended and contacts kept, in numbers
        assert!(ended > 100 && kept > 100, "{ended} ended, {kept} kept");
    }
}
