//! Minimal reader and appending writer for NumPy `.npy` files (format 1.0).
//!
//! Snapshots are stored one field per file, shaped `(frames, particles, k)`,
//! little-endian, C order, so that `numpy.load(path, mmap_mode="r")` reads
//! them with no code of ours. The header is padded to a fixed length so that
//! the frame count can be rewritten in place after every appended frame: a
//! reader always sees a header whose shape covers only complete frames.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Fixed header length (magic + version + header-length field + dict), bytes.
pub const HEADER_LEN: usize = 128;

/// Element types supported by the writer and reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    F64,
    F32,
    I32,
    U8,
}

impl Dtype {
    /// NumPy `descr` string.
    pub fn descr(self) -> &'static str {
        match self {
            Dtype::F64 => "<f8",
            Dtype::F32 => "<f4",
            Dtype::I32 => "<i4",
            Dtype::U8 => "|u1",
        }
    }
    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::F64 => 8,
            Dtype::F32 | Dtype::I32 => 4,
            Dtype::U8 => 1,
        }
    }
    fn from_descr(s: &str) -> Option<Dtype> {
        match s {
            "<f8" => Some(Dtype::F64),
            "<f4" => Some(Dtype::F32),
            "<i4" => Some(Dtype::I32),
            "|u1" | "<u1" => Some(Dtype::U8),
            _ => None,
        }
    }
}

fn header_bytes(dtype: Dtype, shape: &[usize]) -> Vec<u8> {
    let shape_str = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        dtype.descr(),
        shape_str
    );
    let mut h = Vec::with_capacity(HEADER_LEN);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    let dict_len = HEADER_LEN - 10;
    h.extend_from_slice(&(dict_len as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    assert!(h.len() < HEADER_LEN, "npy header too long");
    while h.len() < HEADER_LEN - 1 {
        h.push(b' ');
    }
    h.push(b'\n');
    h
}

/// Write a whole array at once (atomically: temporary file then rename).
pub fn write_array(path: &Path, dtype: Dtype, shape: &[usize], data: &[u8]) -> std::io::Result<()> {
    let n: usize = shape.iter().product();
    assert_eq!(
        n * dtype.size(),
        data.len(),
        "npy data length does not match shape"
    );
    let tmp = path.with_extension("npy.tmp");
    {
        let mut f = File::create(&tmp)?;
        f.write_all(&header_bytes(dtype, shape))?;
        f.write_all(data)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Convert a slice of `f64` to little-endian bytes.
pub fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Appends frames of a fixed per-frame shape to a `.npy` file.
pub struct NpyAppender {
    file: File,
    dtype: Dtype,
    frame_shape: Vec<usize>,
    frames: usize,
    frame_bytes: usize,
}

impl NpyAppender {
    /// Create (truncate) a file for frames of shape `frame_shape`.
    pub fn create(path: &Path, dtype: Dtype, frame_shape: &[usize]) -> std::io::Result<Self> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(path)?;
        let mut shape = vec![0];
        shape.extend_from_slice(frame_shape);
        file.write_all(&header_bytes(dtype, &shape))?;
        let frame_bytes = frame_shape.iter().product::<usize>() * dtype.size();
        Ok(Self {
            file,
            dtype,
            frame_shape: frame_shape.to_vec(),
            frames: 0,
            frame_bytes,
        })
    }

    /// Reopen an existing file, keeping its first `keep_frames` frames and
    /// discarding anything after them (used on resume).
    pub fn reopen(path: &Path, keep_frames: usize) -> std::io::Result<Self> {
        let info = read_header(path)?;
        let file = OpenOptions::new().read(true).write(true).open(path)?;
        let frame_shape = info.shape[1..].to_vec();
        let frame_bytes = frame_shape.iter().product::<usize>() * info.dtype.size();
        let available = info.shape.first().copied().unwrap_or(0);
        if keep_frames > available {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "{}: holds {} frames, {} needed",
                    path.display(),
                    available,
                    keep_frames
                ),
            ));
        }
        file.set_len((HEADER_LEN + keep_frames * frame_bytes) as u64)?;
        let mut me = Self {
            file,
            dtype: info.dtype,
            frame_shape,
            frames: keep_frames,
            frame_bytes,
        };
        me.write_header()?;
        Ok(me)
    }

    fn write_header(&mut self) -> std::io::Result<()> {
        let mut shape = vec![self.frames];
        shape.extend_from_slice(&self.frame_shape);
        self.file.seek(SeekFrom::Start(0))?;
        self.file.write_all(&header_bytes(self.dtype, &shape))?;
        self.file.seek(SeekFrom::End(0))?;
        Ok(())
    }

    /// Append one frame of raw little-endian bytes; then update the header.
    pub fn append(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        assert_eq!(bytes.len(), self.frame_bytes, "npy frame size mismatch");
        self.file.seek(SeekFrom::End(0))?;
        self.file.write_all(bytes)?;
        self.frames += 1;
        self.write_header()
    }

    /// Flush to disk.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.file.sync_data()
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

/// Shape and dtype of a `.npy` file.
#[derive(Debug, Clone)]
pub struct NpyInfo {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub data_offset: usize,
}

fn bad(msg: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, msg)
}

/// Read the header of a `.npy` file (versions 1.0 and 2.0).
pub fn read_header(path: &Path) -> std::io::Result<NpyInfo> {
    let mut f = File::open(path)?;
    let mut pre = [0u8; 12];
    f.read_exact(&mut pre[..10])?;
    if &pre[..6] != b"\x93NUMPY" {
        return Err(bad(format!("{}: not a .npy file", path.display())));
    }
    let (hlen, off) = if pre[6] == 1 {
        (u16::from_le_bytes([pre[8], pre[9]]) as usize, 10)
    } else {
        f.read_exact(&mut pre[10..12])?;
        (
            u32::from_le_bytes([pre[8], pre[9], pre[10], pre[11]]) as usize,
            12,
        )
    };
    let mut dict = vec![0u8; hlen];
    f.read_exact(&mut dict)?;
    let dict = String::from_utf8_lossy(&dict).to_string();
    let descr = dict
        .split("'descr':")
        .nth(1)
        .and_then(|s| s.split('\'').nth(1))
        .ok_or_else(|| bad(format!("{}: no descr in header", path.display())))?;
    let dtype = Dtype::from_descr(descr)
        .ok_or_else(|| bad(format!("{}: unsupported dtype {descr}", path.display())))?;
    if dict.contains("'fortran_order': True") {
        return Err(bad(format!(
            "{}: Fortran order not supported",
            path.display()
        )));
    }
    let shape_s = dict
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split('(').nth(1))
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad(format!("{}: no shape in header", path.display())))?;
    let shape = shape_s
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|e| bad(format!("{e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(NpyInfo {
        dtype,
        shape,
        data_offset: off + hlen,
    })
}

/// Read a whole `.npy` array as `f64` (converting from f32/i32/u8).
pub fn read_f64(path: &Path) -> std::io::Result<(Vec<usize>, Vec<f64>)> {
    let info = read_header(path)?;
    let n: usize = info.shape.iter().product();
    let mut f = File::open(path)?;
    f.seek(SeekFrom::Start(info.data_offset as u64))?;
    let mut buf = vec![0u8; n * info.dtype.size()];
    f.read_exact(&mut buf)
        .map_err(|e| bad(format!("{}: truncated data ({e})", path.display())))?;
    let out = match info.dtype {
        Dtype::F64 => buf
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect(),
        Dtype::F32 => buf
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
            .collect(),
        Dtype::I32 => buf
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as f64)
            .collect(),
        Dtype::U8 => buf.iter().map(|&b| b as f64).collect(),
    };
    Ok((info.shape, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let mut a = NpyAppender::create(&p, Dtype::F64, &[2, 3]).unwrap();
        for k in 0..3 {
            let v: Vec<f64> = (0..6).map(|i| (k * 6 + i) as f64).collect();
            a.append(&f64_bytes(&v)).unwrap();
        }
        drop(a);
        let (shape, data) = read_f64(&p).unwrap();
        assert_eq!(shape, vec![3, 2, 3]);
        assert_eq!(data[17], 17.0);
        let b = NpyAppender::reopen(&p, 1).unwrap();
        assert_eq!(b.frames(), 1);
        drop(b);
        let (shape, data) = read_f64(&p).unwrap();
        assert_eq!(shape, vec![1, 2, 3]);
        assert_eq!(data.len(), 6);
    }
}
