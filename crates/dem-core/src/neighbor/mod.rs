//! Neighbour search: a uniform spatial hash with Verlet-style reuse.
//!
//! The list holds each pair once (j > i, sorted by j within i) within s_i + s_j + skin. It is rebuilt
//! only when some particle has moved more than skin/2 since the last build, so every pair that can
//! touch before then is in it. A reverse index lets each particle sum its pair forces in a fixed
//! order, with no atomics, so results do not depend on the thread count.

mod hash;

pub use hash::build_half_list;

use crate::domain::Domain;
use crate::state::V3;

/// Half neighbour list in CSR form, plus its reverse index.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Verlet skin, m.
    pub skin: f64,
    /// Entries of particle i: `nbr[start[i]..start[i + 1]]`.
    pub start: Vec<u32>,
    /// Partner j of each entry (j > i).
    pub nbr: Vec<u32>,
    /// Entries in which particle j is the partner: `rev_entry[rev_start[j]..rev_start[j + 1]]`.
    pub rev_start: Vec<u32>,
    /// Entry indices, grouped by partner, in increasing order.
    pub rev_entry: Vec<u32>,
    /// Positions at the last build.
    x_ref: Vec<V3>,
    /// Number of builds so far.
    pub builds: u64,
}

/// The lists a rebuild replaced, for carrying contact history over.
pub struct OldList {
    /// Old CSR starts.
    pub start: Vec<u32>,
    /// Old partners.
    pub nbr: Vec<u32>,
}

impl NeighborList {
    /// An empty list with the given skin.
    pub fn new(skin: f64) -> Self {
        NeighborList { skin, ..Default::default() }
    }


    /// Positions at the last build (empty before the first).
    pub fn reference(&self) -> &[V3] {
        &self.x_ref
    }

    /// True when a particle moved more than skin/2 (`max_disp2` is the largest squared
    /// displacement since the last build), or the list was never built.
    pub fn stale(&self, max_disp2: f64, n: usize) -> bool {
        self.start.len() != n + 1 || self.x_ref.len() != n || max_disp2 > (0.5 * self.skin).powi(2)
    }

    /// Rebuilds the list; returns the previous one.
    pub fn build(&mut self, pos: &[V3], radius: &[f64], domain: &Domain) -> OldList {
        let (start, nbr) = build_half_list(pos, radius, domain, self.skin);
        let n = pos.len();
        let mut rev_start = vec![0u32; n + 1];
        for &j in &nbr {
            rev_start[j as usize + 1] += 1;
        }
        for j in 0..n {
            rev_start[j + 1] += rev_start[j];
        }
        let mut fill = rev_start.clone();
        let mut rev_entry = vec![0u32; nbr.len()];
        for (k, &j) in nbr.iter().enumerate() {
            rev_entry[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
        self.rev_start = rev_start;
        self.rev_entry = rev_entry;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(pos);
        self.builds += 1;
        OldList { start: std::mem::replace(&mut self.start, start), nbr: std::mem::replace(&mut self.nbr, nbr) }
    }

    /// Number of pair entries.
    pub fn len(&self) -> usize {
        self.nbr.len()
    }

    /// True when the list holds no pairs.
    pub fn is_empty(&self) -> bool {
        self.nbr.is_empty()
    }

    /// For each new entry, the old entry of the same pair (or `u32::MAX`), by merging the sorted
    /// per-particle lists.
    pub fn carry_map(&self, old: &OldList) -> Vec<u32> {
        let n = self.start.len().saturating_sub(1);
        let mut map = vec![u32::MAX; self.nbr.len()];
        if old.start.len() != self.start.len() {
            return map;
        }
        for i in 0..n {
            let (mut a, ae) = (old.start[i] as usize, old.start[i + 1] as usize);
            for k in self.start[i] as usize..self.start[i + 1] as usize {
                let j = self.nbr[k];
                while a < ae && old.nbr[a] < j {
                    a += 1;
                }
                if a < ae && old.nbr[a] == j {
                    map[k] = a as u32;
                }
            }
        }
        map
    }
}
