//! Neighbour search: a cell list feeding a Verlet (half) list with a skin,
//! periodic in x and y, with per-pair cutoffs `r_i + r_j + skin`.
//!
//! * Positions are wrapped into the box only at a rebuild, and each pair
//!   stores the periodic shift of j; between rebuilds particles may leave the
//!   box by less than half a skin, and the stored shifts stay valid.
//! * The list is rebuilt when some particle has moved more than half the skin
//!   since the last build.
//! * Pairs are sorted by (i, j) with i < j, so the order of every force sum is
//!   canonical: it depends neither on the thread count nor on when the list
//!   was rebuilt. The contact history (`State::contacts`) is carried from
//!   the old list to the new one by a merge over this order.
//! * The same cell list gives each particle its first upstream neighbour for
//!   the shielding model (see [`crate::engine::fluid`]).

use crate::laws::contact::PairCoeffs;
use glam::DVec3;
use rayon::prelude::*;

/// One candidate pair of the Verlet list: 12 bytes, what the distance
/// test of every candidate reads (the law's coefficients, which only the
/// touching pairs need, are in [`NeighborList::coeffs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
pub struct Pair {
    /// First particle (i < j).
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Periodic image of j: the shift added to j's position is
    /// `NeighborList::images[image]` ([`image_code`]).
    pub image: u32,
}

impl Pair {
    /// The periodic shift added to j's position, m, from the image table
    /// `images` ([`image_table`]; no bounds check: the code is masked).
    #[inline(always)]
    pub fn shift(&self, images: &[DVec3; IMAGES]) -> DVec3 {
        images[(self.image as usize) & (IMAGES - 1)]
    }
}

/// Candidate pairs whose grain indices are all below [`Pairs::grains`]
/// (checked where the value is made: by a scan, [`Pairs::new`], or at the
/// list's build, [`NeighborList::checked_pairs`]), so that a kernel
/// checks its grain arrays' length once instead of each pair's indices.
/// Dereferences to the slice.
#[derive(Debug, Clone, Copy)]
pub struct Pairs<'a> {
    list: &'a [Pair],
    grains: usize,
}

impl<'a> Pairs<'a> {
    /// `list`, its indices checked to be below `grains`.
    pub fn new(list: &'a [Pair], grains: usize) -> Self {
        assert!(
            list.iter()
                .all(|p| (p.i as usize) < grains && (p.j as usize) < grains),
            "a pair's grain index is not below {grains}"
        );
        Pairs { list, grains }
    }

    /// Every pair's i and j are below this.
    pub fn grains(&self) -> usize {
        self.grains
    }

    /// Pairs `k * size .. (k + 1) * size` (up to the end): chunk `k` of
    /// `par_chunks(size)`.
    pub fn chunk(&self, k: usize, size: usize) -> Pairs<'a> {
        let n = self.list.len();
        let start = (k * size).min(n);
        Pairs {
            list: &self.list[start..(start + size).min(n)],
            grains: self.grains,
        }
    }
}

impl std::ops::Deref for Pairs<'_> {
    type Target = [Pair];
    fn deref(&self) -> &[Pair] {
        self.list
    }
}

impl Default for Pair {
    /// Particles 0 and 0 with no periodic shift.
    fn default() -> Self {
        Pair {
            i: 0,
            j: 0,
            image: image_code(0, 0),
        }
    }
}

/// The code of the periodic image `(sx, sy)` (each -1, 0 or 1: j's
/// position is shifted by `sx Lx` in x and `sy Ly` in y), an index into
/// [`NeighborList::images`].
#[inline]
pub fn image_code(sx: i64, sy: i64) -> u32 {
    debug_assert!((-1..=1).contains(&sx) && (-1..=1).contains(&sy));
    ((sx + 1) + 3 * (sy + 1)) as u32
}

/// Entries of the image table: the 9 codes of [`image_code`], padded to
/// 16 so that `images[(code & 15)]` needs no bounds check.
pub const IMAGES: usize = 16;

/// The shifts of the 9 periodic images, m, in the order of [`image_code`]
/// (the rest zero): `(sx Lx, sy Ly, 0)`, computed as the cell search
/// computes them, so a pair's shift has the bits it had when each pair
/// stored its own.
pub fn image_table(lx: f64, ly: f64) -> [DVec3; IMAGES] {
    let mut t = [DVec3::ZERO; IMAGES];
    for sy in -1..=1i64 {
        for sx in -1..=1i64 {
            t[image_code(sx, sy) as usize] = DVec3::new(sx as f64 * lx, sy as f64 * ly, 0.0);
        }
    }
    t
}

/// The squared displacement from its position at the last build past
/// which a particle forces a rebuild: half the skin `skin` (m), squared
/// (m^2).
#[inline(always)]
pub fn rebuild_limit2(skin: f64) -> f64 {
    0.25 * skin * skin
}

/// Whether a particle at `p` (m) has moved more than `sqrt(lim2)` from its
/// position `r` at the last build (`lim2` from [`rebuild_limit2`]): the
/// rebuild test of [`NeighborList::needs_rebuild`] and of the Verlet drift.
#[inline(always)]
pub fn moved_past(p: DVec3, r: DVec3, lim2: f64) -> bool {
    (p - r).length_squared() > lim2
}

/// No upstream neighbour.
pub const NONE: u32 = u32::MAX;

/// Verlet list and the cell grid that builds it.
#[derive(Debug, Default)]
pub struct NeighborList {
    /// Candidate pairs sorted by (i, j) ([`NeighborList::pairs`]).
    pairs: Vec<Pair>,
    /// One more than the largest grain index of `pairs` (0 for none),
    /// found at the build.
    grains: usize,
    /// Stiffness and damping of each pair of `pairs` (same index).
    pub coeffs: Vec<PairCoeffs>,
    /// The shifts of the periodic images, m ([`image_table`]).
    pub images: [DVec3; IMAGES],
    /// For particle k, pairs `own_start[k]..own_start[k+1]` have i = k.
    pub own_start: Vec<u32>,
    /// For particle k, `rev()[rev_start[k]..rev_start[k+1]]` are the pairs with j = k.
    pub rev_start: Vec<u32>,
    /// The pair indices in the order of their second particle (each once:
    /// a permutation of `0..pairs.len()` at the last build, which the
    /// gather relies on to read the slots without a check each).
    rev: Vec<u32>,
    /// Positions at the last build, m.
    pub ref_pos: Vec<DVec3>,
    /// First upstream neighbour (index, shift added to its position) for shielding.
    pub upstream: Vec<(u32, DVec3)>,
    /// Number of builds so far.
    pub builds: u64,
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
}

/// Geometry needed by a rebuild.
pub struct Geometry {
    pub lx: f64,
    pub ly: f64,
    /// Verlet skin, m.
    pub skin: f64,
    /// Largest radius, m.
    pub r_max: f64,
    /// Upstream search range for shielding, m (0: no shielding search).
    pub shield_range: f64,
}

struct Grid {
    nx: i64,
    ny: i64,
    nz: i64,
    wx: f64,
    wy: f64,
    wz: f64,
    zmin: f64,
}

impl Grid {
    /// Cells of at least the largest cutoff `2 r_max + skin` (at least 3
    /// per periodic direction), spanning the particles' heights.
    fn new(pos: &[DVec3], geo: &Geometry) -> Grid {
        let cut = 2.0 * geo.r_max + geo.skin;
        let zmin = pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        let zmax = pos.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
        let nx = ((geo.lx / cut).floor() as i64).max(3);
        let ny = ((geo.ly / cut).floor() as i64).max(3);
        let nz = (((zmax - zmin) / cut).floor() as i64 + 1).clamp(1, 1 << 20);
        Grid {
            nx,
            ny,
            nz,
            wx: geo.lx / nx as f64,
            wy: geo.ly / ny as f64,
            wz: cut,
            zmin,
        }
    }
    fn cell(&self, p: DVec3) -> (i64, i64, i64) {
        let cx = ((p.x / self.wx) as i64).clamp(0, self.nx - 1);
        let cy = ((p.y / self.wy) as i64).clamp(0, self.ny - 1);
        let cz = (((p.z - self.zmin) / self.wz) as i64).clamp(0, self.nz - 1);
        (cx, cy, cz)
    }
    fn id(&self, cx: i64, cy: i64, cz: i64) -> usize {
        ((cz * self.ny + cy) * self.nx + cx) as usize
    }
}

impl NeighborList {
    /// The periodic shift added to j's position in pair `p`, m.
    #[inline(always)]
    pub fn shift(&self, p: &Pair) -> DVec3 {
        p.shift(&self.images)
    }

    /// Candidate pairs sorted by (i, j), i < j.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// [`NeighborList::pairs`] with the bound of their grain indices found
    /// at the build, for `n` grains (checked: the bound is at most `n`).
    pub fn checked_pairs(&self, n: usize) -> Pairs<'_> {
        assert!(
            self.grains <= n,
            "the neighbour list was built for more grains"
        );
        Pairs {
            list: &self.pairs,
            grains: self.grains,
        }
    }

    /// The pair indices by their second particle (see `rev_start`): a
    /// permutation of the pair indices of the last build.
    pub fn rev(&self) -> &[u32] {
        &self.rev
    }

    /// True when some particle moved more than half the skin since the last build.
    pub fn needs_rebuild(&self, pos: &[DVec3], skin: f64) -> bool {
        if self.ref_pos.len() != pos.len() {
            return true;
        }
        let lim = rebuild_limit2(skin);
        pos.par_iter()
            .zip(self.ref_pos.par_iter())
            .with_min_len(1024)
            .any(|(p, r)| moved_past(*p, *r, lim))
    }

    /// Rebuild the list. `pos` must already be wrapped into the box.
    /// `coeffs(i, j)` gives the pair coefficients; fixed-fixed pairs are
    /// skipped.
    pub fn rebuild(
        &mut self,
        pos: &[DVec3],
        radius: &[f64],
        fixed: &[bool],
        geo: &Geometry,
        coeffs: &(dyn Fn(usize, usize) -> PairCoeffs + Sync),
    ) {
        let grid = Grid::new(pos, geo);
        self.bin(pos, &grid);
        self.images = image_table(geo.lx, geo.ly);
        self.pairs = self.candidate_pairs(pos, radius, fixed, geo, &grid);
        self.grains = self
            .pairs
            .iter()
            .map(|p| p.i.max(p.j) as usize + 1)
            .max()
            .unwrap_or(0);
        self.coeffs.clear();
        self.coeffs.par_extend(
            self.pairs
                .par_iter()
                .map(|p| coeffs(p.i as usize, p.j as usize)),
        );
        self.index_pairs(pos.len());
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.upstream.clear();
        if geo.shield_range > 0.0 {
            self.upstream = self.upstream_neighbours(pos, radius, fixed, geo, &grid);
        }
        self.builds += 1;
    }

    /// Counting sort of the particles into the cells of `grid`.
    fn bin(&mut self, pos: &[DVec3], grid: &Grid) {
        let n = pos.len();
        let ncell = (grid.nx * grid.ny * grid.nz) as usize;
        self.cell_of.clear();
        self.cell_of.extend(pos.iter().map(|p| {
            let (a, b, c) = grid.cell(*p);
            grid.id(a, b, c) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for k in 0..ncell {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (idx, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = idx as u32;
            fill[c as usize] += 1;
        }
    }

    /// Visit the particles of the cells around `p` (x offsets `dxs`, y and
    /// z offsets -1..=1, periodic in x and y) with the periodic shift of
    /// their cell and its [`image_code`], in a fixed order.
    fn visit(
        &self,
        grid: &Grid,
        geo: &Geometry,
        p: DVec3,
        dxs: std::ops::RangeInclusive<i64>,
        mut f: impl FnMut(u32, DVec3, u32),
    ) {
        let (cx, cy, cz) = grid.cell(p);
        for dz in -1..=1 {
            let z = cz + dz;
            if z < 0 || z >= grid.nz {
                continue;
            }
            for dy in -1..=1 {
                let (y, sy) = wrap(cy + dy, grid.ny);
                for dx in dxs.clone() {
                    let (x, sx) = wrap(cx + dx, grid.nx);
                    let shift = DVec3::new(sx as f64 * geo.lx, sy as f64 * geo.ly, 0.0);
                    let code = image_code(sx, sy);
                    for &j in self.cell(grid.id(x, y, z)) {
                        f(j, shift, code);
                    }
                }
            }
        }
    }

    /// The particles of cell `cid`.
    fn cell(&self, cid: usize) -> &[u32] {
        &self.cell_items[self.cell_start[cid] as usize..self.cell_start[cid + 1] as usize]
    }

    /// Candidate pairs (i < j, within `r_i + r_j + skin`) in (i, j) order,
    /// found in parallel per block of particles.
    fn candidate_pairs(
        &self,
        pos: &[DVec3],
        radius: &[f64],
        fixed: &[bool],
        geo: &Geometry,
        grid: &Grid,
    ) -> Vec<Pair> {
        const BLOCK: usize = 256;
        let n = pos.len();
        let nblocks = n.div_ceil(BLOCK);
        let blocks: Vec<Vec<Pair>> = (0..nblocks)
            .into_par_iter()
            .map(|b| {
                let mut out = Vec::with_capacity(BLOCK * 8);
                let mut row: Vec<Pair> = Vec::with_capacity(32);
                for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                    row.clear();
                    let pi = pos[i];
                    self.visit(grid, geo, pi, -1..=1, |j, shift, image| {
                        let j = j as usize;
                        if j <= i || (fixed[i] && fixed[j]) {
                            return;
                        }
                        let d = pi - (pos[j] + shift);
                        let rc = radius[i] + radius[j] + geo.skin;
                        if d.length_squared() < rc * rc {
                            row.push(Pair {
                                i: i as u32,
                                j: j as u32,
                                image,
                            });
                        }
                    });
                    row.sort_unstable_by_key(|p| p.j);
                    out.extend_from_slice(&row);
                }
                out
            })
            .collect();
        let mut pairs = Vec::with_capacity(blocks.iter().map(|b| b.len()).sum());
        for b in &blocks {
            pairs.extend_from_slice(b);
        }
        pairs
    }

    /// CSR indices of the pairs by their first and by their second particle.
    fn index_pairs(&mut self, n: usize) {
        self.own_start.clear();
        self.own_start.resize(n + 1, 0);
        self.rev_start.clear();
        self.rev_start.resize(n + 1, 0);
        for p in &self.pairs {
            self.own_start[p.i as usize + 1] += 1;
            self.rev_start[p.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.own_start[k + 1] += self.own_start[k];
            self.rev_start[k + 1] += self.rev_start[k];
        }
        self.rev.clear();
        self.rev.resize(self.pairs.len(), 0);
        let mut fill = self.rev_start.clone();
        for (idx, p) in self.pairs.iter().enumerate() {
            let j = p.j as usize;
            self.rev[fill[j] as usize] = idx as u32;
            fill[j] += 1;
        }
    }

    /// Shielding: for each free particle the nearest upstream particle whose
    /// frontal (y-z) footprint overlaps, within the shielding range.
    fn upstream_neighbours(
        &self,
        pos: &[DVec3],
        radius: &[f64],
        fixed: &[bool],
        geo: &Geometry,
        grid: &Grid,
    ) -> Vec<(u32, DVec3)> {
        let kx = ((geo.shield_range / grid.wx).ceil() as i64).min(grid.nx - 1);
        (0..pos.len())
            .into_par_iter()
            .map(|i| {
                if fixed[i] {
                    return (NONE, DVec3::ZERO);
                }
                let pi = pos[i];
                let mut best = (NONE, DVec3::ZERO);
                let mut best_dx = geo.shield_range;
                self.visit(grid, geo, pi, -kx..=0, |j, shift, _| {
                    let j = j as usize;
                    if j == i {
                        return;
                    }
                    let pj = pos[j] + shift;
                    let ddx = pi.x - pj.x;
                    let rs = radius[i] + radius[j];
                    let (ddy, ddz) = (pi.y - pj.y, pi.z - pj.z);
                    if ddx > 0.0
                        && (ddx < best_dx || (ddx == best_dx && j < best.0 as usize))
                        && ddy * ddy + ddz * ddz < rs * rs
                    {
                        best_dx = ddx;
                        best = (j as u32, shift);
                    }
                });
                best
            })
            .collect()
    }
}

/// Periodic wrap of a cell index; returns (index, image shift of the cell).
#[inline]
fn wrap(c: i64, n: i64) -> (i64, i64) {
    if c < 0 {
        (c + n, -1)
    } else if c >= n {
        (c - n, 1)
    } else {
        (c, 0)
    }
}

/// 21 bits of a cell index spread to every third bit of a u64.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The cell indices (x, y, z) of a position in cubic cells of side `cell`
/// (m) of the periodic box `lx` x `ly` (m; x, y wrapped into it, z counted
/// from 0).
fn cell_of(p: DVec3, cell: f64, lx: f64, ly: f64) -> (u64, u64, u64) {
    let index = |v: f64| ((v / cell).floor().max(0.0) as u64).min(0x1f_ffff);
    (
        index(p.x.rem_euclid(lx)),
        index(p.y.rem_euclid(ly)),
        index(p.z),
    )
}

/// The particles sorted by `key(cell indices)`, ties by index: `order[k]`
/// is the particle that comes k-th, a pure function of the positions.
fn order_by<K: Ord>(
    pos: &[DVec3],
    cell: f64,
    lx: f64,
    ly: f64,
    key: impl Fn((u64, u64, u64)) -> K,
) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by_cached_key(|&i| (key(cell_of(pos[i], cell, lx, ly)), i));
    order
}

/// The order of the particles at `pos` along a Morton (Z-order) curve of
/// cubic cells of side `cell` (m) in the periodic box `lx` x `ly` (m; x and y
/// positions are wrapped into it, z is counted from 0): `order[k]` is the
/// particle that comes k-th. Particles in one cell keep their index order,
/// so the order is a pure function of the positions and indices. Renumbering
/// a bed in this order puts grains that are close in space close in memory
/// (`settle.order = "morton"`).
pub fn morton_order(pos: &[DVec3], cell: f64, lx: f64, ly: f64) -> Vec<usize> {
    order_by(pos, cell, lx, ly, |(x, y, z)| {
        spread(x) | spread(y) << 1 | spread(z) << 2
    })
}

/// The order of the particles at `pos` in slabs one cell (`cell`, m) thick
/// across the longer horizontal side of the periodic box `lx` x `ly` (m):
/// the slabs in order along that side, and within a slab the Morton curve
/// of the other two cell indices (the other horizontal one lowest, then z);
/// particles in one cell keep their index order (`settle.order = "slabs"`).
/// A grain's neighbours then lie in its own slab and the two beside it, a
/// few hundred kilobytes of memory however long the bed, where a Morton
/// curve over a bed many times longer than wide jumps far at the edges of
/// its large blocks (docs/performance.md, "Cost against N").
pub fn slab_order(pos: &[DVec3], cell: f64, lx: f64, ly: f64) -> Vec<usize> {
    order_by(pos, cell, lx, ly, |(x, y, z)| {
        let (slab, across) = if lx >= ly { (x, y) } else { (y, x) };
        (slab, spread(across) | spread(z) << 1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 12-byte records with their image codes give every pair within
    /// the cutoff, found by brute force over the 9 periodic images, with
    /// the shift that brings j next to i (grains in the corners of the box
    /// touch across both periodic edges).
    #[test]
    fn image_codes_give_the_pairs_and_shifts_of_a_brute_force_search() {
        let (r, skin) = (0.004, 0.001);
        let (lx, ly) = (7.0 * 1.9 * r, 5.0 * 1.9 * r);
        // two layers of a 7 x 5 lattice 1.9 r apart, the upper one shifted
        // by half a spacing in x and y and 1.2 r up (so each grain is within
        // 1.8 r of four below it), jittered and wrapped into the box
        let mut pos = Vec::new();
        for k in 0..2 {
            for b in 0..5 {
                for a in 0..7 {
                    let jit = 0.1 * r * (((a * 7 + b * 3 + k * 5) % 11) as f64 / 11.0 - 0.5);
                    let h = 0.5 * k as f64;
                    let x = ((a as f64 + h) * lx / 7.0 - 0.2 * r + jit).rem_euclid(lx);
                    let y = ((b as f64 + h) * ly / 5.0 - 0.3 * r - jit).rem_euclid(ly);
                    pos.push(DVec3::new(x, y, r + k as f64 * 1.2 * r));
                }
            }
        }
        let n = pos.len();
        let (radius, fixed) = (vec![r; n], vec![false; n]);
        let geo = Geometry {
            lx,
            ly,
            skin,
            r_max: r,
            shield_range: 0.0,
        };
        let mut nl = NeighborList::default();
        nl.rebuild(&pos, &radius, &fixed, &geo, &|_, _| PairCoeffs::default());
        assert_eq!(std::mem::size_of::<Pair>(), 12);
        assert_eq!(nl.coeffs.len(), nl.pairs().len());
        let cut = 2.0 * r + skin;
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for sy in -1..=1i64 {
                    for sx in -1..=1i64 {
                        let sh = DVec3::new(sx as f64 * lx, sy as f64 * ly, 0.0);
                        if (pos[i] - (pos[j] + sh)).length_squared() < cut * cut {
                            brute.push((i as u32, j as u32, sh));
                        }
                    }
                }
            }
        }
        let found: Vec<(u32, u32, DVec3)> =
            nl.pairs().iter().map(|p| (p.i, p.j, nl.shift(p))).collect();
        assert_eq!(found, brute);
        assert!(brute.len() >= 3 * n, "{} pairs", brute.len());
        // pairs across both periodic edges at once are among them
        assert!(brute.iter().any(|p| p.2.x != 0.0 && p.2.y != 0.0));
        // the bound of the grain indices: the last grain is in a pair
        let checked = nl.checked_pairs(n);
        assert_eq!(checked.grains(), n);
        assert_eq!(checked.chunk(1, 50).len(), 50.min(brute.len() - 50));
        assert_eq!(checked.chunk(1, 50)[0], nl.pairs()[50]);
        let fewer = std::panic::catch_unwind(|| nl.checked_pairs(n - 1).grains());
        assert!(fewer.is_err(), "a list for {n} grains taken for {}", n - 1);
        let bad = [Pair {
            i: 0,
            j: 3,
            image: 4,
        }];
        assert_eq!(Pairs::new(&bad, 4).grains(), 4);
        assert!(std::panic::catch_unwind(|| Pairs::new(&bad, 3).grains()).is_err());
    }

    /// Slabs one cell thick across the longer side come in order along it,
    /// and within a slab the cells follow the Z curve of (across, z);
    /// a box wider than long is cut across y instead.
    #[test]
    fn slab_order_visits_slabs_then_the_z_curve_within() {
        let c = 0.01;
        let at = |x: f64, y: f64, z: f64| DVec3::new((x + 0.5) * c, (y + 0.5) * c, (z + 0.5) * c);
        // (x, y, z) cells -> rank, in a box 4 cells long and 2 wide
        let pts = [
            (at(1.0, 0.0, 0.0), 4),
            (at(0.0, 1.0, 1.0), 3),
            (at(0.0, 0.0, 0.0), 0),
            (at(0.0, 1.0, 0.0), 1),
            (at(0.0, 0.0, 1.0), 2),
            (at(3.0, 1.0, 0.0), 7),
            (at(-1.0, 0.0, 0.0), 6), // wraps to x = 3
            (at(1.0, 0.0, 0.0) + DVec3::new(1e-4, 0.0, 0.0), 5),
        ];
        let pos: Vec<DVec3> = pts.iter().map(|p| p.0).collect();
        let order = slab_order(&pos, c, 4.0 * c, 2.0 * c);
        let ranks: Vec<usize> = order.iter().map(|&i| pts[i].1).collect();
        assert_eq!(ranks, (0..pts.len()).collect::<Vec<_>>());
        // the same box turned by 90 degrees: slabs across y
        let turned: Vec<DVec3> = pos.iter().map(|p| DVec3::new(p.y, p.x, p.z)).collect();
        assert_eq!(slab_order(&turned, c, 2.0 * c, 4.0 * c), order);
    }

    /// The eight cells of a 2x2x2 block come in Z order (x fastest, then y,
    /// then z), the next block in x after them, particles sharing a cell in
    /// index order, and positions outside the periodic box wrap into it.
    #[test]
    fn morton_order_visits_cells_along_the_z_curve() {
        let c = 0.01;
        let at = |x: f64, y: f64, z: f64| DVec3::new((x + 0.5) * c, (y + 0.5) * c, (z + 0.5) * c);
        // particle -> its rank on the curve
        let pts = [
            (at(1.0, 1.0, 1.0), 7),
            (at(2.0, 0.0, 0.0), 8),
            (at(0.0, 0.0, 0.0), 0),
            (at(1.0, 0.0, 0.0), 1),
            (at(0.0, 1.0, 0.0), 2),
            (at(1.0, 1.0, 0.0), 3),
            (at(0.0, 0.0, 1.0), 4),
            (at(1.0, 0.0, 1.0), 5),
            (at(0.0, 1.0, 1.0), 6),
            (at(2.0, 0.0, 0.0) + DVec3::new(1e-4, 0.0, 0.0), 9),
            // x = -0.5 cells wraps to the last column (x = 3.5 cells of 4)
            (at(-1.0, 0.0, 0.0), 10),
        ];
        let pos: Vec<DVec3> = pts.iter().map(|p| p.0).collect();
        let order = morton_order(&pos, c, 4.0 * c, 2.0 * c);
        let ranks: Vec<usize> = order.iter().map(|&i| pts[i].1).collect();
        assert_eq!(ranks, (0..pts.len()).collect::<Vec<_>>());
    }
}
