//! A small PNG encoder for RGB8 images (plotters' bitmap backend is built
//! without its `image` encoder, so the crate writes PNG itself).
//!
//! Rows use the PNG "Sub" filter, and the zlib stream is one fixed-Huffman
//! deflate block whose only back-references are runs (distance 1). Plots
//! are mostly flat colour, which the Sub filter turns into runs of zero
//! bytes, so this compresses them well with no dependency.

use std::io::Write;
use std::path::Path;

struct BitWriter {
    out: Vec<u8>,
    acc: u64,
    nbits: u32,
}

impl BitWriter {
    fn new() -> Self {
        Self {
            out: Vec::new(),
            acc: 0,
            nbits: 0,
        }
    }
    /// Write `n` bits of `v`, least significant first.
    fn bits(&mut self, v: u32, n: u32) {
        self.acc |= (v as u64) << self.nbits;
        self.nbits += n;
        while self.nbits >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.nbits -= 8;
        }
    }
    /// Write a Huffman code of `n` bits, most significant bit first.
    fn code(&mut self, code: u32, n: u32) {
        let mut r = 0;
        for i in 0..n {
            r |= ((code >> i) & 1) << (n - 1 - i);
        }
        self.bits(r, n);
    }
    fn finish(mut self) -> Vec<u8> {
        if self.nbits > 0 {
            self.out.push(self.acc as u8);
        }
        self.out
    }
}

fn lit(w: &mut BitWriter, v: u32) {
    match v {
        0..=143 => w.code(0x30 + v, 8),
        144..=255 => w.code(0x190 + (v - 144), 9),
        256..=279 => w.code(v - 256, 7),
        _ => w.code(0xC0 + (v - 280), 8),
    }
}

const LEN_BASE: [u32; 29] = [
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131,
    163, 195, 227, 258,
];
const LEN_EXTRA: [u32; 29] = [
    0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0,
];

fn length(w: &mut BitWriter, len: u32) {
    let i = LEN_BASE.iter().rposition(|&b| b <= len).unwrap_or(0);
    lit(w, 257 + i as u32);
    if LEN_EXTRA[i] > 0 {
        w.bits(len - LEN_BASE[i], LEN_EXTRA[i]);
    }
    // distance 1: distance code 0, five bits, no extra bits
    w.code(0, 5);
}

fn deflate_fixed(data: &[u8]) -> Vec<u8> {
    let mut w = BitWriter::new();
    w.bits(1, 1); // BFINAL
    w.bits(1, 2); // BTYPE = 01, fixed Huffman
    let mut i = 0;
    while i < data.len() {
        if i > 0 {
            let prev = data[i - 1];
            let mut run = 0;
            while run < 258 && i + run < data.len() && data[i + run] == prev {
                run += 1;
            }
            if run >= 3 {
                length(&mut w, run as u32);
                i += run;
                continue;
            }
        }
        lit(&mut w, data[i] as u32);
        i += 1;
    }
    lit(&mut w, 256);
    w.finish()
}

fn adler32(data: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for chunk in data.chunks(5552) {
        for &x in chunk {
            a += x as u32;
            b += a;
        }
        a %= 65521;
        b %= 65521;
    }
    (b << 16) | a
}

fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (n, t) in table.iter_mut().enumerate() {
        let mut c = n as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *t = c;
    }
    let mut c = 0xFFFF_FFFFu32;
    for &x in data {
        c = table[((c ^ x as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut body = Vec::with_capacity(4 + data.len());
    body.extend_from_slice(kind);
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
}

/// Encode an RGB8 image (`rgb.len() == 3 w h`, rows top to bottom) as PNG.
pub fn encode_rgb(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
    let stride = 3 * w as usize;
    let mut raw = Vec::with_capacity((stride + 1) * h as usize);
    for row in rgb.chunks_exact(stride) {
        raw.push(1); // Sub filter
        for (i, &x) in row.iter().enumerate() {
            let left = if i >= 3 { row[i - 3] } else { 0 };
            raw.push(x.wrapping_sub(left));
        }
    }
    let mut z = vec![0x78, 0x01];
    z.extend_from_slice(&deflate_fixed(&raw));
    z.extend_from_slice(&adler32(&raw).to_be_bytes());
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &z);
    chunk(&mut out, b"IEND", &[]);
    out
}

/// Write an RGB8 image to `path` as PNG.
pub fn write_rgb(path: &Path, rgb: &[u8], w: u32, h: u32) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(&encode_rgb(rgb, w, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal inflater for fixed-Huffman blocks with distance-1 matches,
    /// enough to check that the encoder round-trips.
    fn inflate_fixed_runs(z: &[u8]) -> Vec<u8> {
        let data = &z[2..z.len() - 4];
        let mut pos = 0usize;
        let bit = |pos: &mut usize| -> u32 {
            let b = (data[*pos / 8] >> (*pos % 8)) & 1;
            *pos += 1;
            b as u32
        };
        let bits = |pos: &mut usize, n: u32| -> u32 {
            let mut v = 0;
            for i in 0..n {
                v |= bit(pos) << i;
            }
            v
        };
        assert_eq!(bits(&mut pos, 3), 0b011);
        let mut out: Vec<u8> = Vec::new();
        loop {
            // read a fixed literal/length code MSB-first
            let mut code = 0u32;
            let mut len = 0;
            let sym;
            loop {
                code = (code << 1) | bit(&mut pos);
                len += 1;
                if len == 7 && code <= 0b0010111 {
                    sym = 256 + code;
                    break;
                }
                if len == 8 && (0x30..=0xBF).contains(&code) {
                    sym = code - 0x30;
                    break;
                }
                if len == 8 && (0xC0..=0xC7).contains(&code) {
                    sym = 280 + code - 0xC0;
                    break;
                }
                if len == 9 {
                    sym = 144 + code - 0x190;
                    break;
                }
            }
            if sym < 256 {
                out.push(sym as u8);
            } else if sym == 256 {
                break;
            } else {
                let i = (sym - 257) as usize;
                let l = LEN_BASE[i] + bits(&mut pos, LEN_EXTRA[i]);
                let mut d = 0;
                for _ in 0..5 {
                    d = (d << 1) | bit(&mut pos);
                }
                assert_eq!(d, 0, "only distance 1 is emitted");
                for _ in 0..l {
                    let last = *out.last().unwrap();
                    out.push(last);
                }
            }
        }
        out
    }

    #[test]
    fn png_round_trip_and_known_crc() {
        // CRC of "IEND" is the well-known AE426082
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
        // Adler-32 of "Wikipedia" is 0x11E60398
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
        let (w, h) = (37u32, 5u32);
        let mut rgb = vec![255u8; (3 * w * h) as usize];
        for (i, v) in rgb.iter_mut().enumerate().step_by(7) {
            *v = (i % 251) as u8;
        }
        let png = encode_rgb(&rgb, w, h);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IDAT payload starts after signature (8) + IHDR chunk (25) + len/type (8)
        let idat_len = u32::from_be_bytes(png[33..37].try_into().unwrap()) as usize;
        let z = &png[41..41 + idat_len];
        let raw = inflate_fixed_runs(z);
        assert_eq!(adler32(&raw).to_be_bytes(), z[z.len() - 4..]);
        // undo the Sub filter
        let stride = 3 * w as usize;
        let mut back = Vec::new();
        for row in raw.chunks_exact(stride + 1) {
            assert_eq!(row[0], 1);
            let mut r: Vec<u8> = Vec::with_capacity(stride);
            for i in 0..stride {
                let left = if i >= 3 { r[i - 3] } else { 0 };
                r.push(row[1 + i].wrapping_add(left));
            }
            back.extend(r);
        }
        assert_eq!(back, rgb);
    }
}
