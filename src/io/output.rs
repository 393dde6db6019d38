//! Run-directory outputs: `series.csv` and snapshots (see
//! `docs/output.md`). Output sinks implement [`OutputSink`]. The manifest
//! and the run paths live in [`crate::io::rundir`] (re-exported here).

use crate::config::Precision;
use crate::engine::state::State;
use crate::io::npy::{self, Dtype, NpyAppender};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

pub use crate::io::rundir::{Manifest, RunPaths, Status};

/// Write a file atomically: temporary file, fsync, rename.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// One row of `series.csv`.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct SeriesRow {
    /// s since flow start.
    pub time: f64,
    /// m^2/s.
    pub q: f64,
    pub q_star: f64,
    /// m.
    pub z_bed: f64,
    pub moving: usize,
    /// J.
    pub kinetic_energy: f64,
    pub max_overlap_d50: f64,
    pub contacts: usize,
}

/// Header of `series.csv`.
pub const SERIES_HEADER: &str =
    "time_s,q_m2_s,q_star,z_bed_m,moving,kinetic_energy_j,max_overlap_d50,contacts";

/// The header before the units were part of the names (runs of bedload
/// before 2026-12-15); [`parse_series`] reads both.
const SERIES_HEADER_V0: &str = "time,q,q_star,z_bed,moving,kinetic_energy,max_overlap_d50,contacts";

impl SeriesRow {
    pub fn csv(&self) -> String {
        format!(
            "{:.6},{:.6e},{:.6e},{:.6e},{},{:.6e},{:.6e},{}",
            self.time,
            self.q,
            self.q_star,
            self.z_bed,
            self.moving,
            self.kinetic_energy,
            self.max_overlap_d50,
            self.contacts
        )
    }
}

/// Read `series.csv` (the one reader of the format; columns found by their
/// header names, in any order, each of [`SERIES_HEADER`] required; blank
/// lines and lines starting with `#` skipped). Errors name the file, the
/// line and the column.
pub fn read_series(path: &Path) -> anyhow::Result<Vec<SeriesRow>> {
    use anyhow::Context;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_series(&text, &path.display().to_string())
}

/// [`read_series`] on text; `origin` names the file in errors.
pub fn parse_series(text: &str, origin: &str) -> anyhow::Result<Vec<SeriesRow>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (_, head) = lines
        .next()
        .ok_or_else(|| anyhow::anyhow!("{origin}: empty, no header line"))?;
    let head: Vec<&str> = head.split(',').map(str::trim).collect();
    let mut col = [0usize; 8];
    let names = SERIES_HEADER.split(',').zip(SERIES_HEADER_V0.split(','));
    for (c, (name, old)) in col.iter_mut().zip(names) {
        *c = head
            .iter()
            .position(|h| *h == name || *h == old)
            .ok_or_else(|| anyhow::anyhow!("{origin}: no column `{name}` in the header"))?;
    }
    let mut rows = Vec::new();
    for (i, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let num = |k: usize| cell::<f64>(&f, col[k], k, i, origin, "a number");
        let count = |k: usize| cell::<usize>(&f, col[k], k, i, origin, "a count");
        rows.push(SeriesRow {
            time: num(0)?,
            q: num(1)?,
            q_star: num(2)?,
            z_bed: num(3)?,
            moving: count(4)?,
            kinetic_energy: num(5)?,
            max_overlap_d50: num(6)?,
            contacts: count(7)?,
        });
    }
    Ok(rows)
}

/// Cell `c` (of column `k` of [`SERIES_HEADER`]) of line index `i`, parsed.
fn cell<T: std::str::FromStr>(
    f: &[&str],
    c: usize,
    k: usize,
    i: usize,
    origin: &str,
    what: &str,
) -> anyhow::Result<T> {
    let name = SERIES_HEADER.split(',').nth(k).unwrap_or("?");
    let v = f
        .get(c)
        .ok_or_else(|| anyhow::anyhow!("{origin}, line {}: no column {name}", i + 1))?;
    v.parse().map_err(|_| {
        anyhow::anyhow!(
            "{origin}, line {}: `{v}` in column {name} is not {what}",
            i + 1
        )
    })
}

/// Something that receives output frames.
pub trait OutputSink {
    /// Write one frame.
    fn frame(&mut self, state: &State, row: &SeriesRow) -> std::io::Result<()>;
    /// Flush to disk (at checkpoints and at the end).
    fn sync(&mut self) -> std::io::Result<()>;
}

/// Appends rows to `series.csv`.
pub struct SeriesCsv {
    file: File,
}

impl SeriesCsv {
    /// Create with header (or reopen keeping the first `keep` rows and
    /// dropping the rest, for resume; an error when fewer rows exist).
    pub fn open(path: &Path, keep: Option<usize>) -> std::io::Result<Self> {
        match keep {
            None | Some(0) => {
                let mut file = File::create(path)?;
                writeln!(file, "{SERIES_HEADER}")?;
                Ok(SeriesCsv { file })
            }
            Some(k) => {
                let text = std::fs::read_to_string(path)?;
                let mut out = String::new();
                out.push_str(SERIES_HEADER);
                out.push('\n');
                let rows: Vec<&str> = text.lines().skip(1).take(k).collect();
                if rows.len() < k {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        format!("holds {} rows, {k} needed", rows.len()),
                    ));
                }
                for line in rows {
                    out.push_str(line);
                    out.push('\n');
                }
                atomic_write(path, out.as_bytes())?;
                let file = OpenOptions::new().append(true).open(path)?;
                Ok(SeriesCsv { file })
            }
        }
    }
}

impl OutputSink for SeriesCsv {
    fn frame(&mut self, _state: &State, row: &SeriesRow) -> std::io::Result<()> {
        writeln!(self.file, "{}", row.csv())
    }
    fn sync(&mut self) -> std::io::Result<()> {
        self.file.sync_data()
    }
}

/// Snapshot writer: one `.npy` per field in `snapshots/`.
pub struct Snapshots {
    time: NpyAppender,
    pos: NpyAppender,
    image: NpyAppender,
    vel: NpyAppender,
    omega: NpyAppender,
    precision: Precision,
    lx: f64,
    ly: f64,
    buf: Vec<u8>,
}

impl Snapshots {
    /// Create the snapshot files (or reopen keeping `keep` frames).
    pub fn open(
        dir: &Path,
        state: &State,
        (lx, ly): (f64, f64),
        precision: Precision,
        keep: Option<usize>,
    ) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let n = state.len();
        // every array in particle-id order (the slots' order unless the flow
        // re-sorts the grains, `neighbor.resort_every`)
        let slots = state.slots_by_id();
        let d: Vec<f64> = by_id(&slots, n).map(|k| 2.0 * state.radius[k]).collect();
        npy::write_array(
            &dir.join("diameter.npy"),
            Dtype::F64,
            &[n],
            &npy::f64_bytes(&d),
        )?;
        let fx: Vec<u8> = by_id(&slots, n).map(|k| state.fixed[k] as u8).collect();
        npy::write_array(&dir.join("fixed.npy"), Dtype::U8, &[n], &fx)?;
        if !state.class.is_empty() {
            // a mixture: the class index of each grain (`particles.classes`)
            let class: Vec<u8> = by_id(&slots, n).map(|k| state.class[k]).collect();
            npy::write_array(&dir.join("class.npy"), Dtype::U8, &[n], &class)?;
        }
        let fdt = match precision {
            Precision::F32 => Dtype::F32,
            Precision::F64 => Dtype::F64,
        };
        let open = |name: &str, dt: Dtype, shape: &[usize]| -> std::io::Result<NpyAppender> {
            let p = dir.join(name);
            match keep {
                None | Some(0) => NpyAppender::create(&p, dt, shape),
                Some(k) => NpyAppender::reopen(&p, k),
            }
        };
        Ok(Snapshots {
            time: open("time.npy", Dtype::F64, &[])?,
            pos: open("pos.npy", fdt, &[n, 3])?,
            image: open("image.npy", Dtype::I32, &[n, 2])?,
            vel: open("vel.npy", fdt, &[n, 3])?,
            omega: open("omega.npy", fdt, &[n, 3])?,
            precision,
            lx,
            ly,
            buf: Vec::with_capacity(n * 24),
        })
    }

    fn vec3(buf: &mut Vec<u8>, v: impl Iterator<Item = [f64; 3]>, p: Precision) {
        buf.clear();
        for a in v {
            for x in a {
                match p {
                    Precision::F32 => buf.extend_from_slice(&(x as f32).to_le_bytes()),
                    Precision::F64 => buf.extend_from_slice(&x.to_le_bytes()),
                }
            }
        }
    }
}

impl OutputSink for Snapshots {
    fn frame(&mut self, state: &State, row: &SeriesRow) -> std::io::Result<()> {
        let p = self.precision;
        // wrapped positions with matching image counters
        let (lx, ly) = (self.lx, self.ly);
        let n = state.len();
        let mut imgs: Vec<u8> = Vec::with_capacity(n * 8);
        // rows in particle-id order
        let slots = state.slots_by_id();
        Self::vec3(
            &mut self.buf,
            by_id(&slots, n).map(|k| {
                let (q, im) = (state.pos[k], state.image[k]);
                let (fx, fy) = ((q.x / lx).floor(), (q.y / ly).floor());
                imgs.extend_from_slice(&(im[0] + fx as i32).to_le_bytes());
                imgs.extend_from_slice(&(im[1] + fy as i32).to_le_bytes());
                [q.x - fx * lx, q.y - fy * ly, q.z]
            }),
            p,
        );
        self.pos.append(&self.buf)?;
        self.image.append(&imgs)?;
        let vel = by_id(&slots, n).map(|k| state.vel[k].to_array());
        Self::vec3(&mut self.buf, vel, p);
        self.vel.append(&self.buf)?;
        let omega = by_id(&slots, n).map(|k| state.omega[k].to_array());
        Self::vec3(&mut self.buf, omega, p);
        self.omega.append(&self.buf)?;
        // time last: a frame counts once its time is written
        self.time.append(&row.time.to_le_bytes())?;
        Ok(())
    }
    fn sync(&mut self) -> std::io::Result<()> {
        for a in [
            &mut self.pos,
            &mut self.image,
            &mut self.vel,
            &mut self.omega,
            &mut self.time,
        ] {
            a.sync()?;
        }
        Ok(())
    }
}

/// The slots of particles 0..n in id order ([`State::slots_by_id`]; the
/// identity when `slots` is `None`).
pub(crate) fn by_id(slots: &Option<Vec<usize>>, n: usize) -> impl Iterator<Item = usize> + '_ {
    (0..n).map(move |p| slots.as_ref().map_or(p, |s| s[p]))
}

/// The current UTC time as RFC 3339 (no external crate).
pub fn now_rfc3339() -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, secs) = (t.div_euclid(86400), t.rem_euclid(86400));
    // civil from days (Howard Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        (secs / 60) % 60,
        secs % 60
    )
}

/// Git revision of the source tree, if known at build time or from `git`.
pub fn git_revision() -> Option<String> {
    if let Some(r) = option_env!("BEDLOAD_GIT_REV") {
        return Some(r.to_string());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_round_trip_and_errors() {
        let r = SeriesRow {
            time: 0.25,
            q: 1.5e-6,
            q_star: 0.0316,
            z_bed: 0.031,
            moving: 12,
            kinetic_energy: 2.0e-5,
            max_overlap_d50: 0.004,
            contacts: 900,
        };
        let text = format!("{SERIES_HEADER}\n# comment\n{}\n\n", r.csv());
        let back = parse_series(&text, "s.csv").unwrap();
        assert_eq!(back, vec![r]);
        // columns by name, in any order
        let swapped = "q_star,time,q,z_bed,moving,kinetic_energy,max_overlap_d50,contacts\n0.5,1.0,2e-6,0.03,3,0,0,7\n";
        let b = parse_series(swapped, "s.csv").unwrap();
        assert_eq!((b[0].time, b[0].q_star, b[0].contacts), (1.0, 0.5, 7));
        let e = parse_series("time,q\n", "s.csv").unwrap_err().to_string();
        assert!(e.contains("s.csv") && e.contains("`q_star`"), "{e}");
        let bad = format!("{SERIES_HEADER}\n0.1,x,0,0,0,0,0,0\n");
        let e = parse_series(&bad, "s.csv").unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("`x`") && e.contains("q"),
            "{e}"
        );
        let e = parse_series(&format!("{SERIES_HEADER}\n0.1,0,0,0,1.5,0,0,0\n"), "s.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("moving"), "{e}");
    }
}
