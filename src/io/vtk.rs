//! Export of a run's snapshots to VTK XML PolyData (`.vtp`, one per frame;
//! data arrays as raw appended binary, Float64 or Float32, or as ASCII) plus
//! a `.pvd` collection that ParaView opens as a time series. See docs/analysis.md for a ParaView recipe.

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

/// How the data arrays of a `.vtp` are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// Raw little-endian bytes after the XML (`<AppendedData
    /// encoding="raw">`, UInt64 block headers): about 4 times smaller than
    /// ASCII and read without parsing numbers. The default.
    #[default]
    Binary,
    /// Plain text inside each `<DataArray>` (larger and slower; readable
    /// by eye).
    Ascii,
}

/// Options of [`export_vtk_opts`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VtkOptions {
    /// Constants of the `moving` flag.
    pub threshold: MovingThreshold,
    /// Write every `every`-th frame (0 taken as 1).
    pub every: usize,
    /// Storage of the arrays.
    pub encoding: Encoding,
    /// Floating-point arrays as Float32 (half the size) instead of Float64.
    pub f32: bool,
}

/// [`export_vtk_with`] with the paper's a_u and tau_c* (for u_th) and every
/// frame.
pub fn export_vtk(run_dir: &Path, out_dir: &Path) -> Result<VtkExport> {
    export_vtk_with(run_dir, out_dir, &MovingThreshold::default(), 1)
}

/// [`export_vtk_opts`] with ASCII Float64 arrays.
pub fn export_vtk_with(
    run_dir: &Path,
    out_dir: &Path,
    params: &MovingThreshold,
    every: usize,
) -> Result<VtkExport> {
    let opts = VtkOptions {
        threshold: *params,
        every,
        encoding: Encoding::Ascii,
        f32: false,
    };
    export_vtk_opts(run_dir, out_dir, &opts)
}

/// `omega.npy` of a run as f64 (F*N*3), `None` when the run has none.
pub(crate) fn load_omega(run_dir: &Path, run: &RunData) -> Result<Option<Vec<f64>>> {
    let omega_path = run_dir.join("snapshots").join("omega.npy");
    if !omega_path.exists() {
        return Ok(None);
    }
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
    Ok(Some(data))
}

/// The values of one data array.
enum Values {
    Float(Vec<f64>),
    UInt8(Vec<u8>),
    Int32(Vec<i32>),
}

/// One `<DataArray>`.
struct Array {
    name: &'static str,
    components: usize,
    values: Values,
}

impl Array {
    fn float(name: &'static str, components: usize, v: Vec<f64>) -> Self {
        Array {
            name,
            components,
            values: Values::Float(v),
        }
    }
}

/// Writes the arrays of one `.vtp`: inline text, or appended raw bytes
/// (each block: a UInt64 byte count, then the data) with their offsets.
struct Writer {
    xml: String,
    appended: Vec<u8>,
    encoding: Encoding,
    f32: bool,
}

impl Writer {
    fn array(&mut self, a: &Array) {
        let ty = match (&a.values, self.f32) {
            (Values::Float(_), false) => "Float64",
            (Values::Float(_), true) => "Float32",
            (Values::UInt8(_), _) => "UInt8",
            (Values::Int32(_), _) => "Int32",
        };
        let comps = if a.components > 1 {
            format!(" NumberOfComponents=\"{}\"", a.components)
        } else {
            String::new()
        };
        let _ = write!(
            self.xml,
            "        <DataArray type=\"{ty}\" Name=\"{}\"{comps} format=",
            a.name
        );
        match self.encoding {
            Encoding::Ascii => {
                self.xml.push_str("\"ascii\">\n");
                let line = |s: &mut String, i: usize, v: &dyn Fn(usize) -> String| {
                    s.push_str(&v(i));
                    s.push(if (i + 1).is_multiple_of(a.components) {
                        '\n'
                    } else {
                        ' '
                    });
                };
                match &a.values {
                    Values::Float(v) => (0..v.len()).for_each(|i| {
                        line(&mut self.xml, i, &|i| {
                            if self.f32 {
                                format!("{}", v[i] as f32)
                            } else {
                                format!("{}", v[i])
                            }
                        })
                    }),
                    Values::UInt8(v) => {
                        (0..v.len()).for_each(|i| line(&mut self.xml, i, &|i| v[i].to_string()))
                    }
                    Values::Int32(v) => {
                        (0..v.len()).for_each(|i| line(&mut self.xml, i, &|i| v[i].to_string()))
                    }
                }
                self.xml.push_str("        </DataArray>\n");
            }
            Encoding::Binary => {
                let _ = writeln!(
                    self.xml,
                    "\"appended\" offset=\"{}\"/>",
                    self.appended.len()
                );
                let bytes: Vec<u8> = match &a.values {
                    Values::Float(v) if self.f32 => {
                        v.iter().flat_map(|x| (*x as f32).to_le_bytes()).collect()
                    }
                    Values::Float(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
                    Values::UInt8(v) => v.clone(),
                    Values::Int32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
                };
                self.appended
                    .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
                self.appended.extend_from_slice(&bytes);
            }
        }
    }

    /// The whole file.
    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("    </Piece>\n  </PolyData>\n");
        let mut out = self.xml.into_bytes();
        if self.encoding == Encoding::Binary {
            out.extend_from_slice(b"  <AppendedData encoding=\"raw\">\n   _");
            out.extend_from_slice(&self.appended);
            out.extend_from_slice(b"\n  </AppendedData>\n");
        }
        out.extend_from_slice(b"</VTKFile>\n");
        out
    }
}

/// Write `out_dir/frame_NNNNN.vtp` for every `opts.every`-th frame (NNNNN
/// is the frame index) and `out_dir/run.pvd`, a collection that ParaView
/// opens as a time series. Binary files take 8 (f64) or 4 (f32) bytes per
/// number; ASCII ones about 200 bytes per particle per frame, so a stride
/// helps for long runs.
/// Points are the particle centres (m, wrapped into the box); point data:
/// `radius` (m), `diameter` (m), `velocity` (m/s), `angular_velocity`
/// (rad/s, zero if `omega.npy` is absent), `fixed` (0/1), `moving` (0/1:
/// not fixed and u_x >= u_th, eq. 17 with the options' a_u and tau_c*),
/// in a mixture `class` (the grain class index, `snapshots/class.npy`)
/// and `id`. Each point is also a vertex cell so that ParaView shows the
/// points without a filter.
pub fn export_vtk_opts(run_dir: &Path, out_dir: &Path, opts: &VtkOptions) -> Result<VtkExport> {
    let run = RunData::load(run_dir)?;
    let omega = load_omega(run_dir, &run)?;
    let m = &run.manifest;
    let params = &opts.threshold;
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
    let radius: Vec<f64> = run.diameter.iter().map(|d| 0.5 * d).collect();
    let fixed: Vec<u8> = run.fixed.iter().map(|&f| u8::from(f)).collect();
    let ids: Vec<i32> = (0..n as i32).collect();
    for k in (0..run.frames()).step_by(opts.every.max(1)) {
        let frame = |v: &[f64]| v[k * n * 3..(k + 1) * n * 3].to_vec();
        let (version, header) = match opts.encoding {
            Encoding::Ascii => ("0.1", ""),
            Encoding::Binary => ("1.0", " header_type=\"UInt64\""),
        };
        let mut w = Writer {
            xml: String::with_capacity(4096),
            appended: Vec::with_capacity(n * 100),
            encoding: opts.encoding,
            f32: opts.f32,
        };
        let _ = write!(
            w.xml,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"{version}\" byte_order=\"LittleEndian\"{header}>\n  <PolyData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        );
        w.xml.push_str("      <Points>\n");
        w.array(&Array::float("position", 3, frame(&run.pos)));
        w.xml.push_str("      </Points>\n");
        w.xml
            .push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
        w.array(&Array::float("radius", 1, radius.clone()));
        w.array(&Array::float("diameter", 1, run.diameter.clone()));
        w.array(&Array::float("velocity", 3, frame(&run.vel)));
        let om = omega.as_deref().map_or_else(|| vec![0.0; n * 3], frame);
        w.array(&Array::float("angular_velocity", 3, om));
        let moving = (0..n)
            .map(|p| u8::from(!run.fixed[p] && run.vel_at(k, p)[0] >= u_th))
            .collect();
        let class = (!run.class.is_empty()).then(|| ("class", run.class.clone()));
        for (name, v) in [("fixed", fixed.clone()), ("moving", moving)]
            .into_iter()
            .chain(class)
        {
            w.array(&Array {
                name,
                components: 1,
                values: Values::UInt8(v),
            });
        }
        w.array(&Array {
            name: "id",
            components: 1,
            values: Values::Int32(ids.clone()),
        });
        w.xml.push_str("      </PointData>\n      <Verts>\n");
        w.array(&Array {
            name: "connectivity",
            components: 1,
            values: Values::Int32(ids.clone()),
        });
        w.array(&Array {
            name: "offsets",
            components: 1,
            values: Values::Int32((1..=n as i32).collect()),
        });
        w.xml.push_str("      </Verts>\n");
        let name = format!("frame_{k:05}.vtp");
        let path = out_dir.join(&name);
        write_whole(&path, &w.finish())?;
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
pub(crate) fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::output::atomic_write(path, bytes).map_err(|e| {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let _ = std::fs::remove_file(path.with_extension(format!("{ext}.tmp")));
        anyhow::Error::new(e).context(format!("cannot write {}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appended blocks: each array's offset points at its UInt64 byte
    /// count, followed by its little-endian values.
    #[test]
    fn appended_blocks_have_offsets_and_byte_counts() {
        for f32 in [false, true] {
            let mut w = Writer {
                xml: String::new(),
                appended: Vec::new(),
                encoding: Encoding::Binary,
                f32,
            };
            w.array(&Array::float("a", 3, vec![1.5, -2.0, 0.1]));
            w.array(&Array {
                name: "id",
                components: 1,
                values: Values::Int32(vec![7, 8]),
            });
            let xml = w.xml.clone();
            let bytes = w.finish();
            let start = bytes.windows(2).position(|p| p == b" _").unwrap() + 2;
            let data = &bytes[start..];
            let offsets: Vec<usize> = xml
                .split("offset=\"")
                .skip(1)
                .map(|s| s.split('"').next().unwrap().parse().unwrap())
                .collect();
            let fsize = if f32 { 4 } else { 8 };
            assert_eq!(offsets, vec![0, 8 + 3 * fsize]);
            let count = |o: usize| u64::from_le_bytes(data[o..o + 8].try_into().unwrap());
            assert_eq!(count(0), 3 * fsize as u64);
            assert_eq!(count(offsets[1]), 8);
            let v = &data[8..8 + fsize];
            let x0 = if f32 {
                f32::from_le_bytes(v.try_into().unwrap()) as f64
            } else {
                f64::from_le_bytes(v.try_into().unwrap())
            };
            assert_eq!(x0, 1.5);
            let o = offsets[1] + 8;
            assert_eq!(i32::from_le_bytes(data[o..o + 4].try_into().unwrap()), 7);
            assert!(xml.contains(if f32 { "Float32" } else { "Float64" }));
            assert!(bytes.ends_with(b"\n  </AppendedData>\n</VTKFile>\n"));
        }
    }
}
