//! Initial states: random fill, particle CSV files (scenes and saved beds).

use crate::config::{Config, MAX_CLASSES};
use crate::engine::state::State;
use crate::error::InputError;
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::path::Path;

/// Particles read from a CSV file.
#[derive(Debug, Clone, Default)]
pub struct ParticleSet {
    pub pos: Vec<DVec3>,
    pub vel: Vec<DVec3>,
    pub omega: Vec<DVec3>,
    pub diameter: Vec<f64>,
    pub fixed: Vec<bool>,
    /// Grain class of each particle (the optional `class` column; empty
    /// when the file has none).
    pub class: Vec<u8>,
}

const COLUMNS: [&str; 12] = [
    "x", "y", "z", "d", "vx", "vy", "vz", "wx", "wy", "wz", "fixed", "class",
];

/// Read a particle CSV (`x,y,z,d` required; `vx,vy,vz,wx,wy,wz,fixed` and
/// a mixture's `class` optional). Errors name the file, line and column.
pub fn read_particle_csv(path: &Path) -> Result<ParticleSet, InputError> {
    let name = path.display().to_string();
    let err = |msg: String| InputError::ParticleFile {
        path: name.clone(),
        msg,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| err("empty file (need a header line x,y,z,d,...)".into()))?;
    let cols: Vec<String> = header.split(',').map(|s| s.trim().to_lowercase()).collect();
    let mut idx = [usize::MAX; 12];
    for (c, name_c) in cols.iter().enumerate() {
        match COLUMNS.iter().position(|k| k == name_c) {
            Some(k) => idx[k] = c,
            None => {
                return Err(err(format!(
                    "unknown column `{name_c}` in header; allowed: {}",
                    COLUMNS.join(",")
                )))
            }
        }
    }
    for k in 0..4 {
        if idx[k] == usize::MAX {
            return Err(err(format!(
                "missing required column `{}` (header must name x,y,z,d)",
                COLUMNS[k]
            )));
        }
    }
    let mut set = ParticleSet::default();
    for (ln, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(err(format!(
                "line {}: {} fields, header has {}",
                ln + 1,
                fields.len(),
                cols.len()
            )));
        }
        let mut v = [0.0f64; 12];
        for k in 0..12 {
            if idx[k] == usize::MAX {
                continue;
            }
            let s = fields[idx[k]];
            let x: f64 = s.parse().map_err(|_| {
                err(format!(
                    "line {}: column `{}`: `{s}` is not a number",
                    ln + 1,
                    COLUMNS[k]
                ))
            })?;
            if !x.is_finite() {
                return Err(err(format!(
                    "line {}: column `{}` is not finite ({s})",
                    ln + 1,
                    COLUMNS[k]
                )));
            }
            v[k] = x;
        }
        if v[3] <= 0.0 {
            return Err(err(format!(
                "line {}: diameter d must be > 0, got {}",
                ln + 1,
                v[3]
            )));
        }
        if v[10] != 0.0 && v[10] != 1.0 {
            return Err(err(format!(
                "line {}: fixed must be 0 or 1, got {}",
                ln + 1,
                v[10]
            )));
        }
        set.pos.push(DVec3::new(v[0], v[1], v[2]));
        set.diameter.push(v[3]);
        set.vel.push(DVec3::new(v[4], v[5], v[6]));
        set.omega.push(DVec3::new(v[7], v[8], v[9]));
        set.fixed.push(v[10] == 1.0);
        if idx[11] != usize::MAX {
            if !(v[11] >= 0.0 && v[11] < MAX_CLASSES as f64 && v[11].fract() == 0.0) {
                return Err(err(format!(
                    "line {}: class must be an integer in [0, {}), got {}",
                    ln + 1,
                    MAX_CLASSES,
                    v[11]
                )));
            }
            set.class.push(v[11] as u8);
        }
    }
    if set.pos.is_empty() {
        return Err(err("no particles in file".into()));
    }
    Ok(set)
}

/// Write a particle CSV with full (round-trip) precision, one row per
/// particle in id order; a mixture's state gains the `class` column.
pub fn write_particle_csv(path: &Path, st: &State, lx: f64, ly: f64) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(st.len() * 200);
    let classes = !st.class.is_empty();
    let ncol = if classes { 12 } else { 11 };
    s.push_str(&COLUMNS[..ncol].join(","));
    s.push('\n');
    let slots = st.slots_by_id();
    for i in crate::io::output::by_id(&slots, st.len()) {
        let p = st.pos[i];
        let (x, y) = (p.x.rem_euclid(lx), p.y.rem_euclid(ly));
        let (v, w) = (st.vel[i], st.omega[i]);
        let _ = writeln!(
            s,
            "{x:e},{y:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{}",
            p.z,
            2.0 * st.radius[i],
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z,
            st.fixed[i] as u8
        );
        if classes {
            s.pop();
            let _ = writeln!(s, ",{}", st.class[i]);
        }
    }
    crate::io::output::atomic_write(path, s.as_bytes())
}

/// A hash grid of cells at least `cell` wide, periodic in x and y, for the
/// overlap checks of the fill and of particle files.
struct PeriodicGrid {
    nx: i64,
    ny: i64,
    wx: f64,
    wy: f64,
    wz: f64,
    cells: std::collections::HashMap<(i64, i64, i64), Vec<usize>>,
}

impl PeriodicGrid {
    fn new(lx: f64, ly: f64, cell: f64) -> Self {
        let cell = cell.max(1e-12);
        let nx = ((lx / cell).floor() as i64).max(1);
        let ny = ((ly / cell).floor() as i64).max(1);
        PeriodicGrid {
            nx,
            ny,
            wx: lx / nx as f64,
            wy: ly / ny as f64,
            wz: cell,
            cells: Default::default(),
        }
    }
    fn key(&self, p: DVec3) -> (i64, i64, i64) {
        (
            ((p.x / self.wx).floor() as i64).rem_euclid(self.nx),
            ((p.y / self.wy).floor() as i64).rem_euclid(self.ny),
            (p.z / self.wz).floor() as i64,
        )
    }
    fn insert(&mut self, p: DVec3, i: usize) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(i);
    }
    /// Calls `f(j)` for every stored index in the 27 cells around `p` until
    /// `f` returns false; returns false if it was stopped.
    fn visit_near(&self, p: DVec3, mut f: impl FnMut(usize) -> bool) -> bool {
        let c = self.key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let k = (
                        (c.0 + dx).rem_euclid(self.nx),
                        (c.1 + dy).rem_euclid(self.ny),
                        c.2 + dz,
                    );
                    if let Some(v) = self.cells.get(&k) {
                        for &j in v {
                            if !f(j) {
                                return false;
                            }
                        }
                    }
                }
            }
        }
        true
    }
}

/// Minimum-image separation vector a - b, periodic in x and y, m.
fn min_image(a: DVec3, b: DVec3, lx: f64, ly: f64) -> DVec3 {
    let mut d = a - b;
    d.x -= lx * (d.x / lx).round();
    d.y -= ly * (d.y / ly).round();
    d
}

/// Check a particle set against the box: inside, above the wall, no large overlaps.
pub fn check_particles(set: &ParticleSet, cfg: &Config, what: &str) -> Result<(), InputError> {
    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
    let err = |msg: String| InputError::ParticleFile {
        path: what.into(),
        msg,
    };
    for (i, p) in set.pos.iter().enumerate() {
        if p.x < 0.0 || p.x >= lx || p.y < 0.0 || p.y >= ly {
            return Err(err(format!(
                "particle {} (line {}) at ({}, {}, {}) is outside the box [0, {lx}) x [0, {ly})",
                i,
                i + 2,
                p.x,
                p.y,
                p.z
            )));
        }
        if cfg.domain.wall && p.z < 0.0 {
            return Err(err(format!(
                "particle {i} (line {}) is below the wall (z = {} < 0)",
                i + 2,
                p.z
            )));
        }
    }
    // overlaps larger than the guard, on a periodic hash grid
    let n = set.pos.len();
    let dmax = set.diameter.iter().cloned().fold(0.0, f64::max);
    let lim = cfg.guard.max_overlap_d50 * cfg.particles.size.d50;
    let mut grid = PeriodicGrid::new(lx, ly, dmax);
    for (i, p) in set.pos.iter().enumerate() {
        grid.insert(*p, i);
    }
    for i in 0..n {
        let mut found = None;
        grid.visit_near(set.pos[i], |j| {
            if j > i {
                let ov = 0.5 * (set.diameter[i] + set.diameter[j])
                    - min_image(set.pos[i], set.pos[j], lx, ly).length();
                if ov > lim {
                    found = Some((j, ov));
                    return false;
                }
            }
            true
        });
        if let Some((j, ov)) = found {
            return Err(err(format!(
                "particles {i} and {j} overlap by {ov:.3e} m (> guard.max_overlap_d50 * d50 = {lim:.3e} m)"
            )));
        }
    }
    Ok(())
}

/// A particle set's classes against the config's: a mixture's file needs
/// a `class` column whose indices name classes of `particles.classes`; a
/// one-material config refuses a file with classes.
pub fn check_classes(set: &ParticleSet, cfg: &Config, what: &str) -> Result<(), InputError> {
    let n = cfg.particles.classes.len();
    match (n, set.class.is_empty()) {
        (0, false) => Err(InputError::key(
            "particles.classes",
            format!("{what} has a `class` column but the config lists no grain classes: give the bed's [[particles.classes]]"),
        )),
        (1.., true) => Err(InputError::key(
            "particles.classes",
            format!("the config lists {n} grain classes but {what} has no `class` column"),
        )),
        _ => match set.class.iter().position(|&c| c as usize >= n) {
            Some(i) => Err(InputError::key(
                "particles.classes",
                format!(
                    "{what}: particle {i} (line {}) has class {} but the config lists only {n} classes (0 to {})",
                    i + 2,
                    set.class[i],
                    n.saturating_sub(1)
                ),
            )),
            None => Ok(()),
        },
    }
}

/// The state for a particle set.
pub fn state_from_set(set: ParticleSet, seed: u64) -> State {
    let radius = set.diameter.iter().map(|d| 0.5 * d).collect();
    let mut st = State::new(
        set.pos,
        set.vel,
        set.omega,
        radius,
        set.fixed,
        Pcg64::seed_from_u64(seed),
    );
    st.class = set.class;
    st
}

/// Random sequential fill of N non-overlapping spheres above the wall,
/// in a layer whose solid fraction is `settle.fill_solid_fraction`.
/// Returns the state (particles at rest) and the realised volume d50.
pub fn fill(cfg: &Config) -> Result<State, InputError> {
    let mut rng = Pcg64::seed_from_u64(cfg.seed);
    let n = cfg.particles.n;
    let (mut d, mut class) = cfg.particles.draw(n, &mut rng);
    // place large grains first (better packing), keep the order canonical
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| d[b].total_cmp(&d[a]).then(a.cmp(&b)));
    d = order.iter().map(|&k| d[k]).collect();
    if !class.is_empty() {
        class = order.iter().map(|&k| class[k]).collect();
    }
    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
    let vol: f64 = d
        .iter()
        .map(|x| std::f64::consts::PI / 6.0 * x * x * x)
        .sum();
    let mut height = vol / (cfg.settle.fill_solid_fraction * lx * ly);
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    let mut grid = PeriodicGrid::new(lx, ly, dmax);
    let mut pos: Vec<DVec3> = Vec::with_capacity(n);
    for (k, &dk) in d.iter().enumerate() {
        let rk = 0.5 * dk;
        let mut tries = 0;
        loop {
            tries += 1;
            if tries % 2000 == 0 {
                height *= 1.05;
            }
            if tries > 200_000 {
                return Err(InputError::key(
                    "particles.n",
                    format!("could not place particle {k} of {n} without overlap; lower settle.fill_solid_fraction or n"),
                ));
            }
            let p = DVec3::new(
                rng.gen::<f64>() * lx,
                rng.gen::<f64>() * ly,
                rk + rng.gen::<f64>() * (height - dk).max(0.0) + 0.01 * dmax,
            );
            let ok = grid.visit_near(p, |j| {
                let rs = rk + 0.5 * d[j];
                min_image(p, pos[j], lx, ly).length_squared() >= rs * rs
            });
            if ok {
                grid.insert(p, k);
                pos.push(p);
                break;
            }
        }
    }
    let radius: Vec<f64> = d.iter().map(|x| 0.5 * x).collect();
    let n = pos.len();
    let mut st = State::new(
        pos,
        vec![DVec3::ZERO; n],
        vec![DVec3::ZERO; n],
        radius,
        vec![false; n],
        rng,
    );
    st.class = class;
    Ok(st)
}
