//! A small PNG encoder for RGB8 images (plotters' bitmap backend is built
//! without its `image` encoder, so the crate writes PNG itself).
//!
//! Rows use the PNG "Sub" filter, and the zlib stream is one fixed-Huffman
//! deflate block with greedy LZ77 matching (hash chains over a 32 KiB
//! window). Plots are mostly flat colour, which the Sub filter turns into
//! runs of zero bytes, so this compresses them well with no dependency.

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

const DIST_BASE: [u32; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537,
    2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577,
];
const DIST_EXTRA: [u32; 30] = [
    0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13,
    13,
];

/// Emit a back-reference of `len` (3..=258) bytes at distance `dist`
/// (1..=32768).
fn backref(w: &mut BitWriter, len: u32, dist: u32) {
    let i = LEN_BASE.iter().rposition(|&b| b <= len).unwrap_or(0);
    lit(w, 257 + i as u32);
    if LEN_EXTRA[i] > 0 {
        w.bits(len - LEN_BASE[i], LEN_EXTRA[i]);
    }
    let d = DIST_BASE.iter().rposition(|&b| b <= dist).unwrap_or(0);
    w.code(d as u32, 5);
    if DIST_EXTRA[d] > 0 {
        w.bits(dist - DIST_BASE[d], DIST_EXTRA[d]);
    }
}

const WINDOW: usize = 32768;
const HASH_BITS: u32 = 15;

fn hash3(d: &[u8]) -> usize {
    let v = (d[0] as u32) | ((d[1] as u32) << 8) | ((d[2] as u32) << 16);
    (v.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize
}

/// One fixed-Huffman deflate block with greedy LZ77 matching: each position
/// tries the previous byte (runs) and the last position with the same
/// three-byte hash, up to 16 earlier positions along the hash chain.
fn deflate_fixed(data: &[u8]) -> Vec<u8> {
    let mut w = BitWriter::new();
    w.bits(1, 1); // BFINAL
    w.bits(1, 2); // BTYPE = 01, fixed Huffman
    let n = data.len();
    let mut head = vec![usize::MAX; 1 << HASH_BITS];
    let mut prev = vec![usize::MAX; n];
    let match_len = |a: usize, b: usize| -> usize {
        let max = 258.min(n - b);
        let mut l = 0;
        while l < max && data[a + l] == data[b + l] {
            l += 1;
        }
        l
    };
    let insert = |pos: usize, head: &mut [usize], prev: &mut [usize]| {
        if pos + 3 <= n {
            let h = hash3(&data[pos..]);
            prev[pos] = head[h];
            head[h] = pos;
        }
    };
    let mut i = 0;
    while i < n {
        let mut best = (0usize, 0usize); // (len, dist)
        if i > 0 {
            let l = match_len(i - 1, i);
            if l >= 3 {
                best = (l, 1);
            }
        }
        if i + 3 <= n && best.0 < 258 {
            let mut cand = head[hash3(&data[i..])];
            let mut tries = 0;
            while cand != usize::MAX && i - cand <= WINDOW && tries < 16 {
                let l = match_len(cand, i);
                if l > best.0 {
                    best = (l, i - cand);
                    if l == 258 {
                        break;
                    }
                }
                cand = prev[cand];
                tries += 1;
            }
        }
        if best.0 >= 3 {
            backref(&mut w, best.0 as u32, best.1 as u32);
            for p in i..i + best.0 {
                insert(p, &mut head, &mut prev);
            }
            i += best.0;
        } else {
            lit(&mut w, data[i] as u32);
            insert(i, &mut head, &mut prev);
            i += 1;
        }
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

    /// A minimal inflater for one fixed-Huffman block, enough to check that
    /// the encoder round-trips.
    fn inflate_fixed(z: &[u8]) -> Vec<u8> {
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
                let mut d = 0usize;
                for _ in 0..5 {
                    d = (d << 1) | bit(&mut pos) as usize;
                }
                let dist = (DIST_BASE[d] + bits(&mut pos, DIST_EXTRA[d])) as usize;
                for _ in 0..l {
                    let c = out[out.len() - dist];
                    out.push(c);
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
        // flat areas, a repeated pattern (long-distance matches) and noise
        let (w, h) = (301u32, 40u32);
        let mut rgb = vec![255u8; (3 * w * h) as usize];
        let mut state = 12345u32;
        for (i, v) in rgb.iter_mut().enumerate() {
            if i % 97 < 20 {
                *v = (i % 13) as u8;
            } else if i % 1001 < 30 {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                *v = (state >> 16) as u8;
            }
        }
        let png = encode_rgb(&rgb, w, h);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IDAT payload starts after signature (8) + IHDR chunk (25) + len/type (8)
        let idat_len = u32::from_be_bytes(png[33..37].try_into().unwrap()) as usize;
        let z = &png[41..41 + idat_len];
        let raw = inflate_fixed(z);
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
