//! The pair kernel of the paper's contact law, vectorised across candidate
//! pairs.
//!
//! [`pairs_hertz_mindlin`] evaluates a chunk of candidate pairs `L` at a
//! time as lane arrays (`[f64; L]`) that the compiler maps onto SIMD
//! registers, with branches (touching or not, the no-attraction clamp, the
//! Coulomb cap, the spring rotation's special cases) turned into per-lane
//! selects. It is compiled three times, for AVX-512 (8-lane vectors), AVX2
//! (4-lane vectors) and the baseline (2 lanes, SSE2 on x86-64), from one
//! source, and the path is
//! chosen at run time from the CPU's features ([`KernelPath`]).
//!
//! Each chunk runs in two passes: pass 1 tests every candidate's distance
//! and ends the contacts that do not touch, `L` candidates at a time and
//! without a branch on the outcome ([`pass1_blocks`]); pass 2 evaluates the
//! touching pairs, `L` at a time. Pass 1 reads only what the test needs: a
//! 12-byte [`Pair`] (the two indices and the code of j's periodic image),
//! two positions and two radii; the law's coefficients live in a second
//! array that only pass 2, for the touching pairs, reads.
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
use crate::engine::neighbor::{Pair, IMAGES};
use crate::laws::contact::PairCoeffs;
use glam::DVec3;

/// Which compiled version of the vectorised pair kernel runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// The scalar kernel of `engine::forces` (every contact law).
    Scalar,
    /// Batches of 2 pairs, the baseline instruction set.
    Portable,
    /// Batches of 16 pairs on 4-lane vectors, AVX2.
    Avx2,
    /// Batches of 16 pairs on 8-lane vectors, AVX-512F.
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
    /// AVX-512, not yet measured on a CPU that has AVX-512, so the path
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
            KernelPath::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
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
    pub pairs: &'a [Pair],
    /// The law's coefficients of each pair (read for the touching ones).
    pub coeffs: &'a [PairCoeffs],
    /// The shifts of the periodic images (`NeighborList::images`), m.
    pub images: &'a [DVec3; IMAGES],
    pub springs: &'a mut [DVec3],
    /// The chunk's part of the output buffer: the touching pairs' outputs,
    /// in the order of pass 1's hits (as long as `pairs`).
    pub out: &'a mut [PairOut],
    /// For each pair, where its output is: `base + h` for the `h`-th
    /// touching pair of the chunk, 0 (a slot of zeros) for a pair apart.
    pub slot: &'a mut [u32],
    /// Index of `out[0]` in the whole output buffer.
    pub base: u32,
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
unsafe fn run_avx512(law: HmParams, p: &Kinematics, c: Chunk, mode: SpringMode) -> (usize, f64) {
    run_lanes::<PASS1_BLOCK, AVX512_BATCH>(law, p, c, mode)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(law: HmParams, p: &Kinematics, c: Chunk, mode: SpringMode) -> (usize, f64) {
    run_lanes::<PASS1_BLOCK, AVX2_BATCH>(law, p, c, mode)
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
    let n = c.pairs.len();
    assert!(n <= MAX_CHUNK && c.springs.len() == n && c.out.len() == n && c.slot.len() == n);
    let rk = !matches!(mode, SpringMode::Verlet(_));
    assert!(!rk || c.hist.len() == n);
    let clears_spring = matches!(mode, SpringMode::Verlet(_) | SpringMode::Rk4First);
    let clears_acc = matches!(mode, SpringMode::Rk4First);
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
    if touches(p, c.images, &c.pairs[k]) {
        hits[*nh] = k as u16;
        c.slot[k] = c.base + *nh as u32;
        *nh += 1;
    } else {
        end_contact(c, k, mode);
    }
}

/// Whether pair `pr` touches: `|x_i - (x_j + s)|^2 < (r_i + r_j)^2`, the
/// scalar kernel's test with its grouping (pass 1 on every path).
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
            c.out[start + l] = PairOut {
                f: Batch::v(&b.force, l),
                c: Batch::v(&b.lever, l),
            };
        }
        start += L;
    }
    (nh, max_overlap)
}
