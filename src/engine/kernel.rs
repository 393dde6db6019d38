//! The pair kernel of the paper's contact law, vectorised across candidate
//! pairs.
//!
//! [`pairs_hertz_mindlin`] evaluates a chunk of candidate pairs `L` at a
//! time as lane arrays (`[f64; L]`) that the compiler maps onto SIMD
//! registers, with branches (touching or not, the no-attraction clamp, the
//! Coulomb cap, the spring rotation's special cases) turned into per-lane
//! selects. It is compiled three times, for AVX-512 (8 lanes), AVX2 (4) and
//! the baseline (2 lanes, SSE2 on x86-64), and the path is chosen at run
//! time from the CPU's features and vendor ([`KernelPath`]).
//!
//! Each chunk runs in two passes: pass 1 tests every candidate's distance
//! and ends the contacts that do not touch, `L` candidates at a time and
//! without a branch on the outcome ([`pass1_blocks`]); pass 2 evaluates the
//! touching pairs, `L` at a time. With AVX-512, pass 1 tests eight candidates at a
//! time and pass 2 (velocity Verlet) fetches its inputs with gather and
//! writes its outputs with scatter instructions, straight from and to the
//! state's arrays of 3-vectors; the other paths copy them lane by lane.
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

use crate::engine::forces::{Kinematics, PairOut, Rk4Hist, SpringMode};
use crate::engine::neighbor::Pair;
use glam::DVec3;

/// Which compiled version of the vectorised pair kernel runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// The scalar kernel of `engine::forces` (every contact law).
    Scalar,
    /// 2 lanes, the baseline instruction set.
    Portable,
    /// 4 lanes, AVX2.
    Avx2,
    /// 8 lanes, AVX-512F.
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

    /// The paths chosen by default, in order of preference: those measured
    /// faster than the scalar kernel on the bench bed (docs/performance.md,
    /// CPU time per step, 1 thread, medians of 5, on an Intel Xeon: AVX-512
    /// 0.88-0.92x the scalar kernel's, AVX2 0.93-1.02x (faster with the
    /// fluid on, even without), 2 lanes 1.3x, so the 2-lane path is never
    /// chosen).
    const PREFERRED: [KernelPath; 3] = [KernelPath::Avx512, KernelPath::Avx2, KernelPath::Scalar];

    /// The order on AMD CPUs: AVX2 first. On an AMD EPYC of the Zen 4
    /// generation (family 25, model 17), which has AVX-512, the AVX-512 path
    /// ran at 0.69x the AVX2 path's particle-steps per second (3000-grain
    /// bench bed, no fluid, 1 thread, three alternating rounds) and at
    /// 0.80x on the 15 000-grain bed of run 3b with the fluid on: Zen 4
    /// executes 512-bit instructions as two 256-bit halves, and its
    /// 512-bit gathers and scatters, which that path uses to fetch and
    /// store the lanes, are slow (docs/performance.md, "Kernel paths on
    /// an AMD CPU with AVX-512"). Every path gives the same bits, so the
    /// order changes only the speed.
    const PREFERRED_AMD: [KernelPath; 3] =
        [KernelPath::Avx2, KernelPath::Avx512, KernelPath::Scalar];

    /// Whether the CPU's vendor string (CPUID leaf 0) is AMD's.
    fn cpu_is_amd() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: CPUID leaf 0 exists on every x86-64 CPU
            #[allow(unused_unsafe)]
            let r = unsafe { std::arch::x86_64::__cpuid(0) };
            let mut v = [0u8; 12];
            v[..4].copy_from_slice(&r.ebx.to_le_bytes());
            v[4..8].copy_from_slice(&r.edx.to_le_bytes());
            v[8..].copy_from_slice(&r.ecx.to_le_bytes());
            &v == b"AuthenticAMD"
        }
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    /// Whether this CPU can run the path.
    pub fn available(self) -> bool {
        match self {
            KernelPath::Scalar | KernelPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The preferred path this CPU can run (AVX-512, then AVX2, then the
    /// scalar kernel; on AMD CPUs AVX2 first); `BEDLOAD_KERNEL=scalar|portable|avx2|avx512`
    /// forces one (if available).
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
        let order = if KernelPath::cpu_is_amd() {
            KernelPath::PREFERRED_AMD
        } else {
            KernelPath::PREFERRED
        };
        order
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

/// Outputs of a chunk of pairs.
pub(crate) struct Chunk<'a> {
    pub pairs: &'a [Pair],
    pub springs: &'a mut [DVec3],
    pub out: &'a mut [PairOut],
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
#[target_feature(enable = "avx512f")]
unsafe fn run_avx512(
    law: HmParams,
    p: &Kinematics,
    mut c: Chunk,
    mode: SpringMode,
) -> (usize, f64) {
    let mut hits = [0u16; MAX_CHUNK];
    let nh = pass1_avx512(p, &mut c, mode, &mut hits);
    touching_avx512(law, p, c, mode, &hits[..nh])
}

/// Pass 2 with AVX-512: the touching pairs eight at a time, their inputs
/// fetched with gather instructions and their outputs (spring, force,
/// lever, RK4 history) written with scatter instructions; the contact
/// itself is [`Batch::compute`], as on every path, and the RK4 history
/// follows [`Rk4Hist::record`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn touching_avx512(
    law: HmParams,
    p: &Kinematics,
    c: Chunk,
    mode: SpringMode,
    hits: &[u16],
) -> (usize, f64) {
    use std::arch::x86_64::*;
    const STRIDE: usize = std::mem::size_of::<Pair>();
    const SHIFT: usize = std::mem::offset_of!(Pair, shift);
    const COEFFS: usize = std::mem::offset_of!(Pair, coeffs);
    const OUT: usize = std::mem::size_of::<PairOut>() / 8;
    const HIST: usize = std::mem::size_of::<Rk4Hist>() / 8;
    const PREV: usize = std::mem::offset_of!(Rk4Hist, vt_prev) / 8;
    const ACC: usize = std::mem::offset_of!(Rk4Hist, vt_acc) / 8;
    // the field offsets the gathers rely on
    const _: () = assert!(std::mem::size_of::<DVec3>() == 24 && OUT == 6 && HIST == 6);
    let rk = !matches!(mode, SpringMode::Verlet(_));
    let stores_spring = matches!(mode, SpringMode::Verlet(_) | SpringMode::Rk4First);
    assert!(!rk || c.hist.len() == c.pairs.len());
    let np = p.pos.len();
    assert!(p.vel.len() == np && p.omega.len() == np && p.radius.len() == np);
    assert!(np < (i32::MAX / 3) as usize && c.springs.len() == c.pairs.len());
    assert!(c.out.len() == c.pairs.len() && c.pairs.len() <= MAX_CHUNK);
    let nh = hits.len();
    let mut max_overlap = 0.0f64;
    let mut b = Batch::<8>::new();
    let (pos, vel, omega) = (
        p.pos.as_ptr() as *const f64,
        p.vel.as_ptr() as *const f64,
        p.omega.as_ptr() as *const f64,
    );
    let rec = c.pairs.as_ptr() as *const u8;
    let springs = c.springs.as_mut_ptr() as *mut f64;
    let out = c.out.as_mut_ptr() as *mut f64;
    let hist = c.hist.as_mut_ptr() as *mut f64;
    let mut start = 0;
    while start < nh {
        let m = (nh - start).min(8);
        // lanes past the end repeat the last pair (their stores repeat its values)
        let idx: [i32; 8] = std::array::from_fn(|l| hits[start + l.min(m - 1)] as i32);
        let mut ij = [[0i32; 8]; 2];
        for l in 0..8 {
            let pr = &c.pairs[idx[l] as usize];
            let (i, j) = (pr.i as usize, pr.j as usize);
            assert!(i < np && j < np);
            ij[0][l] = i as i32;
            ij[1][l] = j as i32;
        }
        // SAFETY: every particle index is < np (checked above) and every
        // pair index < the chunk's length (the hits of pass 1), so each
        // gather and scatter stays inside its array; the scatters of
        // repeated lanes write the same values to the same place.
        let k = _mm256_loadu_si256(idx.as_ptr() as *const __m256i);
        let vi = _mm256_loadu_si256(ij[0].as_ptr() as *const __m256i);
        let vj = _mm256_loadu_si256(ij[1].as_ptr() as *const __m256i);
        let three = _mm256_set1_epi32(3);
        let (vi3, vj3, k3) = (
            _mm256_mullo_epi32(vi, three),
            _mm256_mullo_epi32(vj, three),
            _mm256_mullo_epi32(k, three),
        );
        let krec = _mm256_mullo_epi32(k, _mm256_set1_epi32(STRIDE as i32));
        let kout = _mm256_mullo_epi32(k, _mm256_set1_epi32(OUT as i32));
        let khist = _mm256_mullo_epi32(k, _mm256_set1_epi32(HIST as i32));
        let field = |off: usize| _mm512_i32gather_pd::<1>(krec, rec.add(off) as *const f64);
        for q in 0..3 {
            let xi = _mm512_i32gather_pd::<8>(vi3, pos.add(q));
            let xj = _mm512_i32gather_pd::<8>(vj3, pos.add(q));
            let sh = field(SHIFT + 8 * q);
            _mm512_storeu_pd(
                b.d[q].as_mut_ptr(),
                _mm512_sub_pd(xi, _mm512_add_pd(xj, sh)),
            );
            let ui = _mm512_i32gather_pd::<8>(vi3, vel.add(q));
            let uj = _mm512_i32gather_pd::<8>(vj3, vel.add(q));
            _mm512_storeu_pd(b.vij[q].as_mut_ptr(), _mm512_sub_pd(ui, uj));
            _mm512_storeu_pd(
                b.oi[q].as_mut_ptr(),
                _mm512_i32gather_pd::<8>(vi3, omega.add(q)),
            );
            _mm512_storeu_pd(
                b.oj[q].as_mut_ptr(),
                _mm512_i32gather_pd::<8>(vj3, omega.add(q)),
            );
            let sq = _mm512_i32gather_pd::<8>(k3, springs.add(q) as *const f64);
            _mm512_storeu_pd(b.spring[q].as_mut_ptr(), sq);
            if rk {
                let pq = _mm512_i32gather_pd::<8>(khist, hist.add(PREV + q) as *const f64);
                _mm512_storeu_pd(b.prev[q].as_mut_ptr(), pq);
            }
        }
        _mm512_storeu_pd(
            b.ri.as_mut_ptr(),
            _mm512_i32gather_pd::<8>(vi, p.radius.as_ptr()),
        );
        _mm512_storeu_pd(
            b.rj.as_mut_ptr(),
            _mm512_i32gather_pd::<8>(vj, p.radius.as_ptr()),
        );
        use crate::laws::contact::PairCoeffs as Pc;
        use std::mem::offset_of;
        for (lanes, off) in [
            (&mut b.kn, offset_of!(Pc, kn)),
            (&mut b.kt, offset_of!(Pc, kt)),
            (&mut b.en, offset_of!(Pc, en)),
            (&mut b.et, offset_of!(Pc, et)),
        ] {
            _mm512_storeu_pd(lanes.as_mut_ptr(), field(COEFFS + off));
        }
        b.compute(law, mode);
        for q in 0..3 {
            if stores_spring {
                let s_out = _mm512_loadu_pd(b.s_out[q].as_ptr());
                _mm512_i32scatter_pd::<8>(springs.add(q), k3, s_out);
            }
            if rk {
                // Rk4Hist::record: the previous stage's v_t, and the
                // weighted sum (started at stage 1, then acc + w v_t)
                let vt = _mm512_loadu_pd(b.vt[q].as_ptr());
                _mm512_i32scatter_pd::<8>(hist.add(PREV + q), khist, vt);
                let acc = match mode {
                    SpringMode::Rk4Stage(_, w) => {
                        let old = _mm512_i32gather_pd::<8>(khist, hist.add(ACC + q) as *const f64);
                        _mm512_add_pd(old, _mm512_mul_pd(_mm512_set1_pd(w), vt))
                    }
                    _ => vt,
                };
                _mm512_i32scatter_pd::<8>(hist.add(ACC + q), khist, acc);
            }
            let f = _mm512_loadu_pd(b.force[q].as_ptr());
            _mm512_i32scatter_pd::<8>(out.add(q), kout, f);
            let lever = _mm512_loadu_pd(b.lever[q].as_ptr());
            _mm512_i32scatter_pd::<8>(out.add(3 + q), kout, lever);
        }
        for l in 0..m {
            max_overlap = max_overlap.max(b.delta[l]);
        }
        start += 8;
    }
    (nh, max_overlap)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(law: HmParams, p: &Kinematics, c: Chunk, mode: SpringMode) -> (usize, f64) {
    run_lanes::<PASS1_BLOCK, AVX2_BATCH>(law, p, c, mode)
}

/// Pass 1 without a branch on the outcome, `L` candidates at a time: the
/// distance test ([`touches`]), then every candidate's index written to
/// `hits` and the count advanced by its outcome, and the output slot,
/// spring and RK4 history of each pair apart cleared with a bit mask, as
/// [`end_contact`] and [`forces::separated`] clear them. Whether a candidate touches is close to a coin toss (45% do), so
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
    let n = c.pairs.len();
    assert!(n <= MAX_CHUNK && c.springs.len() == n && c.out.len() == n);
    let rk = !matches!(mode, SpringMode::Verlet(_));
    assert!(!rk || c.hist.len() == n);
    let clears_spring = matches!(mode, SpringMode::Verlet(_) | SpringMode::Rk4First);
    let clears_acc = matches!(mode, SpringMode::Rk4First);
    // `v` if `keep` is all ones, +0 if it is zero (the bits of DVec3::ZERO)
    let mask = |v: DVec3, keep: u64| {
        DVec3::new(
            f64::from_bits(v.x.to_bits() & keep),
            f64::from_bits(v.y.to_bits() & keep),
            f64::from_bits(v.z.to_bits() & keep),
        )
    };
    let mut nh = 0;
    let mut k = 0;
    while k + L <= n {
        let blk: &[Pair; L] = c.pairs[k..k + L].try_into().unwrap();
        let mut touch = [false; L];
        for (t, pr) in touch.iter_mut().zip(blk) {
            *t = touches(p, pr);
        }
        for (l, &t) in touch.iter().enumerate() {
            hits[nh] = (k + l) as u16;
            nh += t as usize;
        }
        for (l, &t) in touch.iter().enumerate() {
            let keep = 0u64.wrapping_sub(t as u64);
            let o = &mut c.out[k + l];
            (o.f, o.c) = (mask(o.f, keep), mask(o.c, keep));
            if clears_spring {
                let s = &mut c.springs[k + l];
                *s = mask(*s, keep);
            }
            if rk {
                let h = &mut c.hist[k + l];
                h.vt_prev = mask(h.vt_prev, keep);
                if clears_acc {
                    h.vt_acc = mask(h.vt_acc, keep);
                }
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
    // outputs
    touch: [bool; L],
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
            touch: [false; L],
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
        let pair_ok = c.springs.len() == np && (!rk || c.hist.len() == np);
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
            let pr = pair(l);
            let (pi, pj) = (at(p.pos, ti[l]), at(p.pos, tj[l]));
            self.d[0][l] = pi.x - (pj.x + pr.shift.x);
            self.d[1][l] = pi.y - (pj.y + pr.shift.y);
            self.d[2][l] = pi.z - (pj.z + pr.shift.z);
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
            let co = &pair(l).coeffs;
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
            for (l, &k) in idx.iter().enumerate() {
                // SAFETY: as for the pairs (the history has their length)
                let q = unsafe { c.hist.get_unchecked(k) }.vt_prev;
                self.prev[0][l] = q.x;
                self.prev[1][l] = q.y;
                self.prev[2][l] = q.z;
            }
        }
    }

    /// The contact of every lane: the operations of the scalar kernel, in
    /// its order, with its branches as selects.
    #[inline(always)]
    fn compute(&mut self, law: HmParams, mode: SpringMode) {
        for l in 0..L {
            let (dx, dy, dz) = (self.d[0][l], self.d[1][l], self.d[2][l]);
            let (ri, rj) = (self.ri[l], self.rj[l]);
            let rs = ri + rj;
            let r2 = (dx * dx) + (dy * dy) + (dz * dz);
            self.touch[l] = r2 < rs * rs;
            let dist = r2.sqrt();
            let inv = 1.0 / dist;
            let (nx, ny, nz) = (dx * inv, dy * inv, dz * inv);
            let delta = rs - dist;
            self.delta[l] = delta;
            let wx = ri * self.oi[0][l] + rj * self.oj[0][l];
            let wy = ri * self.oi[1][l] + rj * self.oj[1][l];
            let wz = ri * self.oi[2][l] + rj * self.oj[2][l];
            let vx = self.vij[0][l] - (wy * nz - ny * wz);
            let vy = self.vij[1][l] - (wz * nx - nz * wx);
            let vz = self.vij[2][l] - (wx * ny - nx * wy);
            let vn = (vx * nx) + (vy * ny) + (vz * nz);
            let (tx, ty, tz) = (vx - vn * nx, vy - vn * ny, vz - vn * nz);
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
            // the law (laws::contact::HertzMindlin)
            let sqd = delta.sqrt();
            let qd = sqd.sqrt();
            let mut fn_mag = self.kn[l] * delta * sqd - self.en[l] * qd * vn;
            if law.no_attraction && fn_mag < 0.0 {
                fn_mag = 0.0;
            }
            let kt = self.kt[l] * sqd;
            let et = self.et[l] * qd;
            let mut fx = -kt * ix - et * tx;
            let mut fy = -kt * iy - et * ty;
            let mut fz = -kt * iz - et * tz;
            let cap = law.mu * fn_mag.abs();
            let ft2 = (fx * fx) + (fy * fy) + (fz * fz);
            let slip = ft2 > cap * cap;
            let scale = cap / ft2.sqrt();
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
            self.vt[0][l] = tx;
            self.vt[1][l] = ty;
            self.vt[2][l] = tz;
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

/// Candidates per block of pass 1 on the AVX2 and 2-lane paths, and pairs
/// per batch of pass 2 on the AVX2 path (four independent chains of 4-lane
/// instructions, so that the latencies of the square roots and divisions
/// overlap): chosen by measurement, docs/performance.md.
const PASS1_BLOCK: usize = 16;
const AVX2_BATCH: usize = 16;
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
    run_lanes_touching::<L>(law, p, c, mode, &hits[..nh])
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
    if touches(p, &c.pairs[k]) {
        hits[*nh] = k as u16;
        *nh += 1;
    } else {
        end_contact(c, k, mode);
    }
}

/// Whether pair `pr` touches: `|x_i - (x_j + s)|^2 < (r_i + r_j)^2`, the
/// scalar kernel's test with its grouping (pass 1 on every path but
/// AVX-512, whose gathers do the same operations).
#[inline(always)]
fn touches(p: &Kinematics, pr: &Pair) -> bool {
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
    let d = xi - (xj + pr.shift);
    let rs = ri + rj;
    d.length_squared() < rs * rs
}

/// Pair `k` of the chunk does not touch: spring, RK4 history and output end.
#[inline(always)]
fn end_contact(c: &mut Chunk, k: usize, mode: SpringMode) {
    let h = if matches!(mode, SpringMode::Verlet(_)) {
        None
    } else {
        Some(&mut c.hist[k])
    };
    crate::engine::forces::separated(&mut c.springs[k], h, mode);
    c.out[k] = PairOut::default();
}

/// Pass 1 with AVX-512: the distance test of eight candidates at a time,
/// their positions, shifts and radii fetched with gather instructions. The
/// operations are the scalar test's, `|x_i - (x_j + s)|^2 < (r_i + r_j)^2`
/// with the same grouping, so the same pairs touch.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pass1_avx512(
    p: &Kinematics,
    c: &mut Chunk,
    mode: SpringMode,
    hits: &mut [u16; MAX_CHUNK],
) -> usize {
    use std::arch::x86_64::*;
    let n = c.pairs.len();
    let np = p.pos.len();
    assert!(p.radius.len() == np && np < (i32::MAX / 3) as usize);
    assert!(n <= MAX_CHUNK && c.springs.len() == n && c.out.len() == n);
    let pos = p.pos.as_ptr() as *const f64;
    let rad = p.radius.as_ptr();
    const STRIDE: usize = std::mem::size_of::<Pair>();
    const SHIFT: usize = std::mem::offset_of!(Pair, shift);
    // byte offsets of the eight lanes' shifts from the first pair's record
    let lane_off = _mm256_setr_epi32(
        SHIFT as i32,
        (STRIDE + SHIFT) as i32,
        (2 * STRIDE + SHIFT) as i32,
        (3 * STRIDE + SHIFT) as i32,
        (4 * STRIDE + SHIFT) as i32,
        (5 * STRIDE + SHIFT) as i32,
        (6 * STRIDE + SHIFT) as i32,
        (7 * STRIDE + SHIFT) as i32,
    );
    let mut nh = 0;
    let mut k = 0;
    while k + 8 <= n {
        let (mut ii, mut jj) = ([0i32; 8], [0i32; 8]);
        for l in 0..8 {
            let pr = &c.pairs[k + l];
            let (i, j) = (pr.i as usize, pr.j as usize);
            assert!(i < np && j < np);
            (ii[l], jj[l]) = (i as i32, j as i32);
        }
        // SAFETY: every index was checked to be < np, the length of `pos`
        // (3 np f64) and `radius`; the shifts lie inside pairs k..k+8 (< n).
        let vi = _mm256_loadu_si256(ii.as_ptr() as *const __m256i);
        let vj = _mm256_loadu_si256(jj.as_ptr() as *const __m256i);
        let three = _mm256_set1_epi32(3);
        let (vi3, vj3) = (_mm256_mullo_epi32(vi, three), _mm256_mullo_epi32(vj, three));
        let rec = (c.pairs.as_ptr() as *const u8).add(k * STRIDE) as *const f64;
        let comp = |q: usize| {
            let xi = _mm512_i32gather_pd::<8>(vi3, pos.add(q));
            let xj = _mm512_i32gather_pd::<8>(vj3, pos.add(q));
            let sh =
                _mm512_i32gather_pd::<1>(lane_off, (rec as *const u8).add(8 * q) as *const f64);
            _mm512_sub_pd(xi, _mm512_add_pd(xj, sh))
        };
        let (dx, dy, dz) = (comp(0), comp(1), comp(2));
        let r2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
            _mm512_mul_pd(dz, dz),
        );
        let rs = _mm512_add_pd(
            _mm512_i32gather_pd::<8>(vi, rad),
            _mm512_i32gather_pd::<8>(vj, rad),
        );
        let touch = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, _mm512_mul_pd(rs, rs));
        for l in 0..8 {
            hits[nh] = (k + l) as u16;
            nh += ((touch >> l) & 1) as usize;
        }
        let mut apart = !touch;
        while apart != 0 {
            let l = apart.trailing_zeros() as usize;
            apart &= apart - 1;
            end_contact(c, k + l, mode);
        }
        k += 8;
    }
    while k < n {
        pass1_one(p, c, k, mode, hits, &mut nh);
        k += 1;
    }
    nh
}

/// Pass 2 of a chunk: the touching pairs `hits`, `L` at a time.
#[inline(always)]
fn run_lanes_touching<const L: usize>(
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
        b.load(&idx, &c, p, rk);
        b.compute(law, mode);
        for (l, &k) in idx.iter().enumerate().take(m) {
            max_overlap = max_overlap.max(b.delta[l]);
            if let SpringMode::Verlet(_) | SpringMode::Rk4First = mode {
                c.springs[k] = Batch::v(&b.s_out, l);
            }
            if rk {
                c.hist[k].record(mode, Batch::v(&b.vt, l));
            }
            c.out[k] = PairOut {
                f: Batch::v(&b.force, l),
                c: Batch::v(&b.lever, l),
            };
        }
        start += L;
    }
    (nh, max_overlap)
}
