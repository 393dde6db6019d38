//! Export of a run's snapshots to VTK XML PolyData (`.vtp`, one per frame,
//! plain ASCII data arrays) plus a `.pvd` collection that ParaView opens as
//! a time series. See docs/analysis.md for a ParaView recipe.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::io::npy;
use crate::io::rundir::RunData;
use crate::laws::transport::{self, threshold_velocity};

/// The constants of eq. 17 behind the `moving` array (dimensionless;
/// default: the paper's a_u = 5, tau_c* = 0.051).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingThreshold {
    /// a_u of u_th = a_u (u_tau - u_tauc).
    pub a_u: f64,
    /// tau_c* of u_tauc.
    pub tau_c_star: f64,
}

impl Default for MovingThreshold {
    fn default() -> Self {
        MovingThreshold {
            a_u: transport::A_U,
            tau_c_star: transport::TAU_C_STAR,
        }
    }
}

/// What [`export_vtk`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct VtkExport {
    /// The collection file.
    pub pvd: PathBuf,
    /// One `.vtp` per frame.
    pub frames: Vec<PathBuf>,
    /// Threshold velocity used for the `moving` array (m/s).
    pub u_th: f64,
}

/// [`export_vtk_with`] with the paper's a_u and tau_c* (for u_th) and every
/// frame.
pub fn export_vtk(run_dir: &Path, out_dir: &Path) -> Result<VtkExport> {
    export_vtk_with(run_dir, out_dir, &MovingThreshold::default(), 1)
}

/// Write `out_dir/frame_NNNNN.vtp` for every `every`-th frame (NNNNN is the
/// frame index; `every` = 0 is taken as 1) and `out_dir/run.pvd`. ASCII
/// files are large (about 200 bytes per particle per frame), so a stride
/// helps for long runs.
/// Points are the particle centres (m, wrapped into the box); point data:
/// `radius` (m), `diameter` (m), `velocity` (m/s), `angular_velocity`
/// (rad/s, zero if `omega.npy` is absent), `fixed` (0/1), `moving` (0/1:
/// not fixed and u_x >= u_th, eq. 17 with `params.a_u` and
/// `params.tau_c_star`) and `id`. Each point is also a vertex cell so that
/// ParaView shows the points without a filter.
pub fn export_vtk_with(
    run_dir: &Path,
    out_dir: &Path,
    params: &MovingThreshold,
    every: usize,
) -> Result<VtkExport> {
    let run = RunData::load(run_dir)?;
    let omega_path = run_dir.join("snapshots").join("omega.npy");
    let omega = if omega_path.exists() {
        let (shape, data) = npy::read_f64(&omega_path)
            .with_context(|| format!("cannot read {}", omega_path.display()))?;
        if shape != [run.frames(), run.n, 3] {
            anyhow::bail!(
                "{}: shape {:?}, expected [{}, {}, 3]",
                omega_path.display(),
                shape,
                run.frames(),
                run.n
            );
        }
        Some(data)
    } else {
        None
    };
    let m = &run.manifest;
    let (_, u_th) = threshold_velocity(
        m.u_tau,
        params.tau_c_star,
        m.rho_s,
        m.rho_f,
        m.g,
        m.d50_nominal,
        params.a_u,
    );
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let n = run.n;
    let mut frames = Vec::with_capacity(run.frames());
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for k in (0..run.frames()).step_by(every.max(1)) {
        let mut s = String::with_capacity(n * 160 + 2048);
        let _ = write!(
            s,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        );
        s.push_str("      <Points>\n        <DataArray type=\"Float64\" Name=\"position\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        for p in 0..n {
            let x = run.pos_at(k, p);
            let _ = writeln!(s, "{} {} {}", x[0], x[1], x[2]);
        }
        s.push_str("        </DataArray>\n      </Points>\n");
        s.push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
        let scalar = |s: &mut String, name: &str, ty: &str, f: &dyn Fn(usize) -> String| {
            let _ = writeln!(
                s,
                "        <DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
            );
            for p in 0..n {
                s.push_str(&f(p));
                s.push('\n');
            }
            s.push_str("        </DataArray>\n");
        };
        scalar(&mut s, "radius", "Float64", &|p| {
            format!("{}", 0.5 * run.diameter[p])
        });
        scalar(&mut s, "diameter", "Float64", &|p| {
            format!("{}", run.diameter[p])
        });
        s.push_str("        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        for p in 0..n {
            let v = run.vel_at(k, p);
            let _ = writeln!(s, "{} {} {}", v[0], v[1], v[2]);
        }
        s.push_str("        </DataArray>\n");
        s.push_str("        <DataArray type=\"Float64\" Name=\"angular_velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        for p in 0..n {
            match &omega {
                Some(w) => {
                    let i = (k * n + p) * 3;
                    let _ = writeln!(s, "{} {} {}", w[i], w[i + 1], w[i + 2]);
                }
                None => s.push_str("0 0 0\n"),
            }
        }
        s.push_str("        </DataArray>\n");
        scalar(&mut s, "fixed", "UInt8", &|p| {
            u8::from(run.fixed[p]).to_string()
        });
        scalar(&mut s, "moving", "UInt8", &|p| {
            u8::from(!run.fixed[p] && run.vel_at(k, p)[0] >= u_th).to_string()
        });
        scalar(&mut s, "id", "Int32", &|p| p.to_string());
        s.push_str("      </PointData>\n");
        s.push_str("      <Verts>\n        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
        for p in 0..n {
            let _ = writeln!(s, "{p}");
        }
        s.push_str("        </DataArray>\n        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
        for p in 0..n {
            let _ = writeln!(s, "{}", p + 1);
        }
        s.push_str(
            "        </DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n",
        );
        let name = format!("frame_{k:05}.vtp");
        let path = out_dir.join(&name);
        write_whole(&path, s.as_bytes())?;
        let _ = writeln!(
            pvd,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{name}\"/>",
            run.time[k]
        );
        frames.push(path);
    }
    pvd.push_str("  </Collection>\n</VTKFile>\n");
    let pvd_path = out_dir.join("run.pvd");
    write_whole(&pvd_path, pvd.as_bytes())?;
    Ok(VtkExport {
        pvd: pvd_path,
        frames,
        u_th,
    })
}

/// Write a file whole or not at all (temp file + rename; the temp file is
/// removed on failure, e.g. a full disk), naming the path in the error.
fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::output::atomic_write(path, bytes).map_err(|e| {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let _ = std::fs::remove_file(path.with_extension(format!("{ext}.tmp")));
        anyhow::Error::new(e).context(format!("cannot write {}", path.display()))
    })
}
