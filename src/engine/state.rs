//! The simulation state: everything a checkpoint holds, in plain
//! serialisable structs. Steppers keep only scratch buffers and constants
//! derived from the state and the config, so a stepper can be dropped and
//! rebuilt at any step (`Stepper::from_config`) without changing a bit.

use crate::engine::tracker::BedTracker;
use glam::DVec3;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Phase of the run protocol (SPEC section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Gravity (and buoyancy) and contacts only, until at rest.
    Settle,
    /// Fluid on (or, for dry scenes, the main dynamics): spin-up + window.
    Flow,
    /// Done.
    Done,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Settle => "settle",
            Phase::Flow => "flow",
            Phase::Done => "done",
        }
    }
}

/// Particles (structure of arrays) and everything else that evolves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Centre positions, m (wrapped into the box at each neighbour rebuild).
    pub pos: Vec<DVec3>,
    /// Velocities, m/s.
    pub vel: Vec<DVec3>,
    /// Angular velocities, rad/s.
    pub omega: Vec<DVec3>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Fixed (roughness) particles never move.
    pub fixed: Vec<bool>,
    /// Periodic image counters (x, y): unwrapped x = x + image.0 * Lx.
    pub image: Vec<[i32; 2]>,
    /// Force at the current state, N (needed by velocity Verlet's first kick).
    pub force: Vec<DVec3>,
    /// Torque at the current state, N m.
    pub torque: Vec<DVec3>,
    /// The contact history: tangential springs of pairs and wall contacts.
    pub contacts: ContactHistory,
    /// The flow: whether the fluid acts and where its zero plane lies.
    pub flow: FlowState,
    /// Rolling springs, N m, of every pair and wall contact
    /// (`contact.rolling_friction` > 0; empty when it is off): the same
    /// keys and storage as `contacts`, holding the elastic rolling torque.
    pub rolling: ContactHistory,
    /// Fluctuating fluid velocity seen by each grain, m/s (`flow.turbulence`;
    /// empty when it is off, zero at the start of the flow phase).
    pub fluctuation: Vec<DVec3>,
    /// Grain class of each particle, an index into `particles.classes`
    /// (empty when the bed has no classes: one material).
    pub class: Vec<u8>,
    /// Current phase.
    pub phase: Phase,
    /// Steps done since the start of the current phase.
    pub phase_step: u64,
    /// Steps done in total.
    pub step: u64,
    /// Bed-surface tracker.
    pub tracker: BedTracker,
    /// Random number generator (portable PCG64).
    pub rng: Pcg64,
    /// Output frames written in the flow phase.
    pub frames: u64,
    /// Simulated time the bed took to settle, s (once settled in this run).
    pub settle_time: Option<f64>,
    /// Wall-clock seconds spent on the run so far, all sessions together.
    pub wall_seconds: f64,
    /// The particle id of each slot, once the flow has re-sorted the grains
    /// (`neighbor.resort_every`): slot k holds particle `id[k]`, the row of
    /// the bed and of every output. Empty while slot and id are the same
    /// (always, unless re-sorting is on). Outputs are written in id order
    /// ([`State::slots_by_id`]). The last field, so that a checkpoint of
    /// format 4, which lacks it, decodes with it empty.
    pub id: Vec<u32>,
}

/// The fluid's part of the state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FlowState {
    /// Fluid forces (drag) act: the flow phase of a run with a fluid.
    pub drag_on: bool,
    /// Zero-velocity plane of the log law, m: `z_bed - z1` of the tracker.
    pub z_zero: f64,
}

/// Tangential springs, m: the contact history of every pair and wall
/// contact (SPEC section 2).
///
/// While stepping, `pairs` and `springs` are aligned with the neighbour
/// list's candidate pairs, sorted by (i, j); a rebuild re-keys them
/// ([`ContactHistory::rekey`]). In a checkpoint only the springs with a
/// non-zero bit are stored (serialised as sorted `(i, j, spring)` triples),
/// which the first rebuild after loading re-keys the same way.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "StoredHistory", into = "StoredHistory")]
pub struct ContactHistory {
    /// Pair keys (i, j), i < j, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Spring of each key, m (zero when the pair does not touch).
    pub springs: Vec<DVec3>,
    /// Spring of each particle's wall contact, m.
    pub wall: Vec<DVec3>,
}

impl ContactHistory {
    /// No contacts, for `n` particles.
    pub fn new(n: usize) -> Self {
        ContactHistory {
            pairs: Vec::new(),
            springs: Vec::new(),
            wall: vec![DVec3::ZERO; n],
        }
    }

    /// Carry the springs over to a new sorted list of keys (a neighbour
    /// rebuild): a key found in the old list keeps its spring, a new key
    /// starts at zero, a key no longer listed is dropped.
    pub fn rekey(&mut self, keys: impl ExactSizeIterator<Item = (u32, u32)>) {
        let old_keys = std::mem::take(&mut self.pairs);
        let old = std::mem::take(&mut self.springs);
        self.pairs.reserve(keys.len());
        self.springs.reserve(keys.len());
        let mut k = 0;
        for key in keys {
            while k < old_keys.len() && old_keys[k] < key {
                k += 1;
            }
            let s = if k < old_keys.len() && old_keys[k] == key {
                old[k]
            } else {
                DVec3::ZERO
            };
            self.pairs.push(key);
            self.springs.push(s);
        }
    }

    /// Forget every contact (the saved bed starts with no history).
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.springs.clear();
        self.wall.iter_mut().for_each(|s| *s = DVec3::ZERO);
    }

    /// Pair springs with a non-zero bit, as sorted (i, j, spring) triples.
    pub fn nonzero_pairs(&self) -> Vec<(u32, u32, DVec3)> {
        self.pairs
            .iter()
            .zip(&self.springs)
            .filter(|(_, s)| s.to_array().iter().any(|c| c.to_bits() != 0))
            .map(|(&(i, j), &s)| (i, j, s))
            .collect()
    }
}

/// How a [`ContactHistory`] is stored: the non-zero pair springs only.
#[derive(Serialize, Deserialize)]
struct StoredHistory {
    pairs: Vec<(u32, u32, DVec3)>,
    wall: Vec<DVec3>,
}

impl From<ContactHistory> for StoredHistory {
    fn from(h: ContactHistory) -> Self {
        StoredHistory {
            pairs: h.nonzero_pairs(),
            wall: h.wall,
        }
    }
}

impl From<StoredHistory> for ContactHistory {
    fn from(s: StoredHistory) -> Self {
        ContactHistory {
            pairs: s.pairs.iter().map(|p| (p.0, p.1)).collect(),
            springs: s.pairs.iter().map(|p| p.2).collect(),
            wall: s.wall,
        }
    }
}

impl State {
    /// Renumber the particles: particle k of the result is particle
    /// `order[k]` of `self` (`order` a permutation of 0..n). Every
    /// per-particle array moves with them: positions, velocities, spins,
    /// radii, fixed flags, images, forces, torques, wall springs,
    /// fluctuations and classes. The pair springs are keyed by particle
    /// index and are not carried: the pair history must be empty (as it is
    /// for a bed about to be saved), else this panics.
    pub fn permute(&mut self, order: &[usize]) {
        assert!(
            self.contacts.pairs.is_empty() && self.rolling.pairs.is_empty(),
            "State::permute needs an empty pair history"
        );
        self.move_particles(order);
    }

    /// Re-sort the grains in the middle of a run (`neighbor.resort_every`):
    /// slot k of the result holds the particle of slot `order[k]` (`order` a
    /// permutation of 0..n). Unlike [`State::permute`] the particles keep
    /// their ids ([`State::id`], so outputs stay in id order) and their
    /// contact history: every pair key (i, j) becomes (i', j') in the new
    /// slots, put back as (min, max) with the spring negated when the two
    /// swap (the spring of a pair is i's tangential displacement relative to
    /// j, and the rolling spring i's elastic torque, both odd in the
    /// exchange), then sorted as a rebuild expects.
    pub fn resort(&mut self, order: &[usize]) {
        let n = self.len();
        assert_eq!(order.len(), n, "a permutation of every particle");
        let mut slot = vec![u32::MAX; n];
        for (k, &o) in order.iter().enumerate() {
            assert!(slot[o] == u32::MAX, "a permutation of every particle");
            slot[o] = k as u32;
        }
        let remap = |h: &mut ContactHistory| {
            let mut keyed: Vec<((u32, u32), DVec3)> = h
                .pairs
                .iter()
                .zip(&h.springs)
                .map(|(&(i, j), &s)| {
                    let (a, b) = (slot[i as usize], slot[j as usize]);
                    if a < b {
                        ((a, b), s)
                    } else {
                        ((b, a), -s)
                    }
                })
                .collect();
            keyed.sort_unstable_by_key(|e| e.0);
            (h.pairs, h.springs) = keyed.into_iter().unzip();
        };
        remap(&mut self.contacts);
        remap(&mut self.rolling);
        if self.id.is_empty() {
            self.id = (0..n as u32).collect();
        }
        self.move_particles(order);
    }

    /// The slots in particle-id order: `slots_by_id()[p]` is the slot of
    /// particle p; `None` while slot and id are the same.
    pub fn slots_by_id(&self) -> Option<Vec<usize>> {
        if self.id.is_empty() {
            return None;
        }
        let mut slots = vec![0; self.id.len()];
        for (k, &p) in self.id.iter().enumerate() {
            slots[p as usize] = k;
        }
        Some(slots)
    }

    /// The particle id of slot k.
    pub fn id_of(&self, k: usize) -> usize {
        self.id.get(k).map_or(k, |&p| p as usize)
    }

    /// Move every per-particle array (and the ids, if any) to `order`.
    fn move_particles(&mut self, order: &[usize]) {
        let n = self.len();
        assert_eq!(order.len(), n, "a permutation of every particle");
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            if !v.is_empty() {
                *v = order.iter().map(|&k| v[k]).collect();
            }
        }
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.omega, order);
        apply(&mut self.radius, order);
        apply(&mut self.fixed, order);
        apply(&mut self.image, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.contacts.wall, order);
        apply(&mut self.rolling.wall, order);
        apply(&mut self.fluctuation, order);
        apply(&mut self.class, order);
        apply(&mut self.id, order);
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// A state from particle data.
    pub fn new(
        pos: Vec<DVec3>,
        vel: Vec<DVec3>,
        omega: Vec<DVec3>,
        radius: Vec<f64>,
        fixed: Vec<bool>,
        rng: Pcg64,
    ) -> Self {
        let n = pos.len();
        State {
            pos,
            vel,
            omega,
            radius,
            fixed,
            image: vec![[0, 0]; n],
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            contacts: ContactHistory::new(n),
            flow: FlowState::default(),
            rolling: ContactHistory::default(),
            fluctuation: Vec::new(),
            class: Vec::new(),
            phase: Phase::Settle,
            phase_step: 0,
            step: 0,
            tracker: BedTracker::default(),
            rng,
            frames: 0,
            settle_time: None,
            wall_seconds: 0.0,
            id: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A re-sort moves every per-particle array, keeps the ids, and carries
    /// each pair's springs to its new slots, negated where the pair's two
    /// grains swap order.
    #[test]
    fn resort_keeps_ids_and_carries_the_springs() {
        let p = |x: f64| DVec3::new(x, 0.0, 0.0);
        let mut s = State::new(
            vec![p(0.0), p(1.0), p(2.0)],
            vec![p(10.0), p(11.0), p(12.0)],
            vec![DVec3::ZERO; 3],
            vec![0.1, 0.2, 0.3],
            vec![false, true, false],
            rand_pcg::Pcg64::seed_from_u64(1),
        );
        s.contacts.pairs = vec![(0, 1), (0, 2), (1, 2)];
        s.contacts.springs = vec![p(1.0), p(2.0), p(3.0)];
        s.rolling = ContactHistory::new(3);
        s.rolling.pairs = vec![(1, 2)];
        s.rolling.springs = vec![DVec3::Y];
        // new slot 0 <- old 2, 1 <- 0, 2 <- 1
        s.resort(&[2, 0, 1]);
        assert_eq!(s.id, vec![2, 0, 1]);
        assert_eq!(s.radius, vec![0.3, 0.1, 0.2]);
        assert_eq!(s.fixed, vec![false, false, true]);
        assert_eq!(s.vel[0], p(12.0));
        // old (0,1) -> (1,2); old (0,2) -> (1,0), swapped; old (1,2) -> (2,0), swapped
        assert_eq!(s.contacts.pairs, vec![(0, 1), (0, 2), (1, 2)]);
        assert_eq!(s.contacts.springs, vec![-p(2.0), -p(3.0), p(1.0)]);
        assert_eq!(s.rolling.pairs, vec![(0, 2)]);
        assert_eq!(s.rolling.springs, vec![-DVec3::Y]);
        // outputs read slots in id order
        assert_eq!(s.slots_by_id(), Some(vec![1, 2, 0]));
        assert_eq!((s.id_of(0), s.id_of(2)), (2, 1));
        // a second re-sort composes with the first
        s.resort(&[1, 2, 0]);
        assert_eq!(s.id, vec![0, 1, 2]);
        assert_eq!(s.radius, vec![0.1, 0.2, 0.3]);
        assert_eq!(s.contacts.springs, vec![p(1.0), p(2.0), p(3.0)]);
        assert_eq!(s.rolling.springs, vec![DVec3::Y]);
    }
}
