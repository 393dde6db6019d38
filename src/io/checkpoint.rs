//! Checkpoints: the whole evolving state of a run in one file, written
//! atomically, from which `bedload resume` continues bit for bit (see
//! `docs/reliability.md`).
//!
//! File layout (all integers little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 9 | magic `BEDLOADCK` |
//! | 4 | format version (u32), [`FORMAT_VERSION`] |
//! | 8 | FNV-1a 64 hash of the resolved config text (`config.toml`) |
//! | 8 | payload length (u64) |
//! | 8 | FNV-1a 64 hash of the payload |
//! | ... | payload: the [`State`] as postcard bytes |

use crate::engine::state::State;
use crate::error::InputError;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// First bytes of every checkpoint file.
pub const MAGIC: &[u8; 9] = b"BEDLOADCK";
/// Version of the checkpoint format this build reads and writes.
/// (2: the state with its contact history; 3: the state gained `fluctuation`;
/// 4: the state gained `class`, the grain class of each particle; 5: the
/// state gained `id`, its last field, the particle id of each slot.)
pub const FORMAT_VERSION: u32 = 5;
/// The oldest format this build still reads: a format-4 payload is a
/// format-5 one without the `id` field, which postcard writes last, as one
/// byte (an empty vector: slots are ids).
pub const OLDEST_READ: u32 = 4;
const HEADER_LEN: usize = 9 + 4 + 8 + 8 + 8;

/// File name of the latest checkpoint in a run directory.
pub const FILE: &str = "checkpoint.bin";
/// File name of the checkpoint before it (kept until a new one is complete).
pub const PREV_FILE: &str = "checkpoint.prev.bin";

/// FNV-1a, 64 bit: a hash that is stable across platforms and Rust versions.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Hash of a resolved config text.
pub fn config_hash(config_text: &str) -> u64 {
    fnv1a(config_text.as_bytes())
}

/// Encode a checkpoint of `state` (taken right after a forced neighbour
/// rebuild; `state.frames` output frames belong to it) to bytes.
pub fn encode(state: &State, config_hash: u64) -> Vec<u8> {
    let payload = postcard::to_stdvec(state).expect("checkpoint serialises");
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&config_hash.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Decode a checkpoint; returns it with the config hash it was written for.
/// `what` names the file in messages.
pub fn decode(bytes: &[u8], what: &str) -> Result<(State, u64), InputError> {
    let bad = |msg: String| InputError::Other(format!("checkpoint {what}: {msg}"));
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad(
            "not a bedload checkpoint (wrong magic bytes); the file is corrupt".into(),
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(bad(format!(
            "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
    let version = u32::from_le_bytes(bytes[9..13].try_into().unwrap());
    if !(OLDEST_READ..=FORMAT_VERSION).contains(&version) {
        return Err(bad(format!(
            "format version {version}, but this bedload {} reads versions {OLDEST_READ} to {FORMAT_VERSION}; resume it with the bedload version that wrote it",
            env!("CARGO_PKG_VERSION")
        )));
    }
    let hash = u64_at(13);
    let len = u64_at(21);
    let sum = u64_at(29);
    let payload = &bytes[HEADER_LEN..];
    if (payload.len() as u64) < len {
        return Err(bad(format!(
            "truncated: the header announces {len} bytes of data, the file holds {}",
            payload.len()
        )));
    }
    if payload.len() as u64 != len {
        return Err(bad(format!(
            "corrupt: {} bytes of data after the header, {len} expected",
            payload.len()
        )));
    }
    if fnv1a(payload) != sum {
        return Err(bad(
            "corrupt: checksum mismatch (the data was damaged after it was written)".into(),
        ));
    }
    let upgraded;
    let payload = if version == 4 {
        // format 4 lacks the last field, `id`: an empty vector is one 0 byte
        upgraded = [payload, &[0u8]].concat();
        &upgraded[..]
    } else {
        payload
    };
    let s: State =
        postcard::from_bytes(payload).map_err(|e| bad(format!("corrupt: cannot decode ({e})")))?;
    let n = s.pos.len();
    let lens = [
        s.vel.len(),
        s.omega.len(),
        s.radius.len(),
        s.fixed.len(),
        s.image.len(),
        s.force.len(),
        s.torque.len(),
        s.contacts.wall.len(),
    ];
    let keys_ok = s.contacts.pairs.len() == s.contacts.springs.len()
        && s.contacts
            .pairs
            .iter()
            .all(|p| p.0 < p.1 && (p.1 as usize) < n)
        && s.contacts.pairs.windows(2).all(|w| w[0] < w[1]);
    let ids_ok = s.id.is_empty()
        || (s.id.len() == n && {
            let mut seen = vec![false; n];
            s.id.iter()
                .all(|&p| (p as usize) < n && !std::mem::replace(&mut seen[p as usize], true))
        });
    if lens.iter().any(|&l| l != n) || !keys_ok || !ids_ok {
        return Err(bad("corrupt: inconsistent particle arrays".into()));
    }
    Ok((s, hash))
}

/// Write `bytes` as `dir/checkpoint.bin` atomically: temporary file, fsync,
/// the old checkpoint renamed to `checkpoint.prev.bin`, the new one renamed
/// into place, directory fsync. Returns the path written. On error the
/// temporary file is removed and the previous checkpoint is untouched.
pub fn write_atomic(dir: &Path, bytes: &[u8]) -> Result<PathBuf, (PathBuf, std::io::Error)> {
    let path = dir.join(FILE);
    let tmp = dir.join("checkpoint.bin.tmp");
    let res = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err((tmp, e));
    }
    if path.exists() {
        std::fs::rename(&path, dir.join(PREV_FILE)).map_err(|e| (path.clone(), e))?;
    }
    std::fs::rename(&tmp, &path).map_err(|e| (path.clone(), e))?;
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(path)
}

/// Read the latest checkpoint of a run directory: `checkpoint.bin`, or
/// `checkpoint.prev.bin` when a crash came between the two renames of
/// [`write_atomic`]. Returns the checkpoint, its config hash and its path.
pub fn read_latest(dir: &Path) -> Result<(State, u64, PathBuf), InputError> {
    let path = dir.join(FILE);
    let prev = dir.join(PREV_FILE);
    let p = if path.exists() {
        path
    } else if prev.exists() {
        prev
    } else {
        return Err(InputError::Other(format!(
            "no checkpoint in {}: the run stopped before its first checkpoint; start it again with `bedload run {} --out {} --force`",
            dir.display(),
            dir.join("config.toml").display(),
            dir.display()
        )));
    };
    let bytes = std::fs::read(&p)
        .map_err(|e| InputError::Other(format!("checkpoint {}: cannot read: {e}", p.display())))?;
    let (ck, hash) = decode(&bytes, &p.display().to_string()).map_err(|e| {
        let damaged = !e.to_string().contains("format version");
        if damaged && p.ends_with(FILE) && dir.join(PREV_FILE).exists() {
            InputError::Other(format!(
                "{e}; the previous checkpoint {} may be intact: rename it to {FILE} to resume from it",
                dir.join(PREV_FILE).display()
            ))
        } else {
            e
        }
    })?;
    Ok((ck, hash, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use rand::SeedableRng;

    fn sample() -> State {
        let mut s = State::new(
            vec![DVec3::new(0.1, 0.2, 0.3); 3],
            vec![DVec3::new(-0.0, 1e-300, f64::MIN_POSITIVE); 3],
            vec![DVec3::ZERO; 3],
            vec![0.003; 3],
            vec![false, true, false],
            rand_pcg::Pcg64::seed_from_u64(7),
        );
        s.contacts.pairs = vec![(0, 2)];
        s.contacts.springs = vec![DVec3::new(1e-9, -0.0, 3.0)];
        s.flow.z_zero = 0.01;
        s.flow.drag_on = true;
        s.settle_time = Some(0.3);
        s.wall_seconds = 2.0;
        s
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let ck = sample();
        let b = encode(&ck, 42);
        let (back, h) = decode(&b, "x").unwrap();
        assert_eq!(h, 42);
        assert_eq!(back, ck);
        assert_eq!(back.vel[0].x.to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.contacts.springs[0].y.to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            postcard::to_stdvec(&back).unwrap(),
            postcard::to_stdvec(&ck).unwrap()
        );
    }

    #[test]
    fn only_touching_springs_are_stored() {
        let mut ck = sample();
        ck.contacts.pairs = vec![(0, 1), (0, 2), (1, 2)];
        ck.contacts.springs = vec![DVec3::ZERO, DVec3::new(0.0, -0.0, 0.0), DVec3::X];
        let (back, _) = decode(&encode(&ck, 1), "x").unwrap();
        assert_eq!(back.contacts.pairs, vec![(0, 2), (1, 2)]);
    }

    #[test]
    fn damage_is_detected() {
        let ck = sample();
        let b = encode(&ck, 1);
        for cut in [0, 5, 20, b.len() - 1] {
            assert!(decode(&b[..cut], "x").is_err(), "cut {cut}");
        }
        let mut c = b.clone();
        let k = c.len() - 10;
        c[k] ^= 1;
        let e = decode(&c, "x").unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        let mut v = b.clone();
        v[9] = 9;
        let e = decode(&v, "x").unwrap_err().to_string();
        assert!(e.contains("format version 9"), "{e}");
    }

    /// A checkpoint of format 4 (before `id`) still resumes: the same
    /// payload without the last byte, the empty `id`.
    #[test]
    fn format_4_decodes_with_slots_as_ids() {
        let ck = sample();
        let b = encode(&ck, 3);
        assert_eq!(*b.last().unwrap(), 0, "an empty id vector is one 0 byte");
        let payload = &b[HEADER_LEN..b.len() - 1];
        let mut v4 = b[..HEADER_LEN].to_vec();
        v4[9..13].copy_from_slice(&4u32.to_le_bytes());
        v4[21..29].copy_from_slice(&(payload.len() as u64).to_le_bytes());
        v4[29..37].copy_from_slice(&fnv1a(payload).to_le_bytes());
        v4.extend_from_slice(payload);
        let (back, h) = decode(&v4, "x").unwrap();
        assert_eq!((back, h), (ck, 3));
    }

    /// Ids are kept, and must be a permutation of the slots.
    #[test]
    fn ids_round_trip_and_are_checked() {
        let mut ck = sample();
        ck.id = vec![2, 0, 1];
        let (back, _) = decode(&encode(&ck, 1), "x").unwrap();
        assert_eq!(back.id, vec![2, 0, 1]);
        for bad in [vec![0, 0, 1], vec![0, 1, 3], vec![0, 1]] {
            ck.id = bad;
            let e = decode(&encode(&ck, 1), "x").unwrap_err().to_string();
            assert!(e.contains("inconsistent"), "{e}");
        }
    }
}
