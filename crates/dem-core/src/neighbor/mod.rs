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
use crate::walls::Wall;

/// Half neighbour list in CSR form, plus its reverse index.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Verlet skin, m.
    pub skin: f64,
    /// Extra reach of non-contact forces (cohesion, bond capture), m: pairs within
    /// s_i + s_j + range + skin are listed.
    pub range: f64,
    /// Entries of particle i: `nbr[start[i]..start[i + 1]]`.
    pub start: Vec<u32>,
    /// Partner j of each entry (j > i).
    pub nbr: Vec<u32>,
    /// Particle i of each entry (the row `start` puts it in), for passes that walk the entries
    /// without walking the rows.
    pub owner: Vec<u32>,
    /// Entries in which particle j is the partner: `rev_entry[rev_start[j]..rev_start[j + 1]]`.
    /// Kept only by a list made [`Self::with_reverse`] (the hard-sphere and hybrid integrators
    /// read it); else empty, 4 bytes a particle and 4 an entry saved.
    pub rev_start: Vec<u32>,
    /// Entry indices, grouped by partner, in increasing order.
    pub rev_entry: Vec<u32>,
    /// Whether the reverse index is kept.
    reverse: bool,
    /// The entries whose partner j lies in a later pair block ([`PAIR_BLOCK`]) than their
    /// particle i, the cross entries: their slots ([`Self::out_shift`]) are
    /// `cross_slot[cross_start[j]..cross_start[j + 1]]`, in increasing order (the pair pass sums
    /// the others within their block; the particle pass adds these).
    pub cross_start: Vec<u32>,
    /// Slots of the cross entries, grouped by partner, in increasing order.
    pub cross_slot: Vec<u32>,
    /// Where the pair pass leaves a cross entry's force for the particle pass: the cross entries
    /// numbered in entry order, so that a block's are a contiguous range of slots, and entry e of
    /// particle i (a cross entry) has slot `e - out_shift[i]` (a row sorted by partner ends with
    /// its cross entries).
    pub out_shift: Vec<u32>,
    /// The slots of pair block b: `block_slot[b]..block_slot[b + 1]`.
    pub block_slot: Vec<u32>,
    /// Wall candidates of particle i: `wall_ids[wall_start[i]..wall_start[i + 1]]`, the walls
    /// whose surface was within s_i + skin at the last build (increasing wall index).
    pub wall_start: Vec<u32>,
    /// Wall index of each candidate slot.
    pub wall_ids: Vec<u32>,
    /// Particle of each candidate slot (the row `wall_start` puts it in), for the wall pass,
    /// which walks the slots rather than every particle's row.
    pub wall_owner: Vec<u32>,
    /// The particles with a cross-block entry (a pair reaching from an earlier block), in
    /// increasing order: those whose force the particle pass sums itself (for the others, the
    /// pair pass's block sums, which hold their wall contacts too, and gravity are the whole
    /// force).
    pub special: Vec<u32>,
    /// Wall origins at the last build.
    wall_ref: Vec<V3>,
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
    /// Old wall-candidate starts.
    pub wall_start: Vec<u32>,
    /// Old wall candidates.
    pub wall_ids: Vec<u32>,
}

impl NeighborList {
    /// An empty list with the given skin.
    pub fn new(skin: f64) -> Self {
        NeighborList { skin, ..Default::default() }
    }

    /// An empty list with the given skin that also lists pairs up to `range` apart (surfaces).
    pub fn with_range(skin: f64, range: f64) -> Self {
        NeighborList { skin, range, ..Default::default() }
    }

    /// The list, keeping its reverse index (`rev_start`, `rev_entry`) from build to build if
    /// `keep`.
    pub fn with_reverse(self, keep: bool) -> Self {
        NeighborList { reverse: keep, ..self }
    }

    /// Positions at the last build (empty before the first).
    pub fn reference(&self) -> &[V3] {
        &self.x_ref
    }

    /// Widens the skin to ten reaches when a fresh list could not cover `reach` (the distance a
    /// particle may travel in a step) for long: a build must leave every particle less than
    /// skin / 2 from missing a partner. Returns true if it did (the list must then be rebuilt).
    pub fn widen_for(&mut self, reach: f64) -> bool {
        if 2.0 * reach < 0.8 * self.skin {
            return false;
        }
        self.skin = 10.0 * reach; // a list then lasts about four steps
        true
    }

    /// The skin that makes a soft-sphere step cheapest for particles of largest diameter `d`
    /// that move by up to `u` per step, among 0.05 d to 1.05 d (and at least 4 u, so the list
    /// lasts a few steps). A step pays for the listed pairs not yet touching, about
    /// `SHELL ((1 + s/d)^3 - 1)` per particle in a dense packing (half list, rho d^3 = 1.15), and
    /// for a build every n_b = s / (2 u) - 1 steps, `BUILD` such entries per particle each; both
    /// constants are measured (the settle scene at 10^4 on this project's machines: a build 0.69
    /// us per particle, an entry 0.0039 us per step).
    pub fn cheapest_skin(d: f64, u: f64) -> f64 {
        const SHELL: f64 = 2.4;
        const BUILD: f64 = 180.0;
        let cost = |sigma: f64| {
            let n_b = if u > 0.0 { (sigma * d / (2.0 * u) - 1.0).max(1.0) } else { f64::INFINITY };
            SHELL * ((1.0 + sigma).powi(3) - 1.0) + BUILD / n_b
        };
        let sigma = (0..=40).map(|k| 0.05 + 0.025 * k as f64).min_by(|a, b| cost(*a).total_cmp(&cost(*b))).unwrap_or(0.4);
        (sigma * d).max(4.0 * u)
    }

    /// True when the list may miss a contact: a particle's displacement since the last build
    /// (`max_disp2` is the largest squared one) plus the walls' (`wall_disp`) plus the reach of a
    /// contact beginning within the step (`reach`) exceeds skin/2; or the list was never built.
    pub fn stale(&self, max_disp2: f64, wall_disp: f64, reach: f64, n: usize) -> bool {
        self.start.len() != n + 1 || self.x_ref.len() != n || max_disp2.sqrt() + wall_disp + reach > 0.5 * self.skin
    }

    /// Largest displacement of a wall origin since the last build at time t, m.
    pub fn wall_drift(&self, walls: &[Wall], t: f64) -> f64 {
        if self.wall_ref.len() != walls.len() {
            return f64::INFINITY;
        }
        walls.iter().zip(&self.wall_ref).map(|(w, o)| (w.origin_at(t) - o).norm()).fold(0.0, f64::max)
    }

    /// Rebuilds the list (walls placed at time t); returns the previous one.
    pub fn build(&mut self, pos: &[V3], radius: &[f64], domain: &Domain, walls: &[Wall], t: f64, removed: &[bool]) -> OldList {
        let skip = removed.iter().any(|&r| r).then_some(removed);
        let (start, nbr) = build_half_list(pos, radius, domain, self.skin + self.range, skip);
        let n = pos.len();
        let placed: Vec<_> = walls.iter().map(|w| w.at(t)).collect();
        let mut wall_start = Vec::with_capacity(n + 1);
        let mut wall_ids = Vec::new();
        wall_start.push(0u32);
        for i in 0..n {
            if removed[i] {
                wall_start.push(wall_ids.len() as u32);
                continue;
            }
            for (w, p) in placed.iter().enumerate() {
                if p.closest(&pos[i], radius[i] + self.skin).is_some() {
                    wall_ids.push(w as u32);
                }
            }
            wall_start.push(wall_ids.len() as u32);
        }
        self.wall_ref = placed.iter().map(|p| p.origin).collect();
        let (rev_start, rev_entry) = reverse_index(&nbr, n);
        self.owner = owner_index(&start);
        (self.out_shift, self.block_slot) = slot_index(&start, &nbr);
        (self.cross_start, self.cross_slot) = cross_index(&start, &rev_start, &rev_entry, &self.owner, &self.out_shift);
        self.keep_reverse(rev_start, rev_entry);
        self.special = special_index(&self.cross_start);
        self.wall_owner = owner_index(&wall_start);
        self.x_ref.clear();
        self.x_ref.extend_from_slice(pos);
        self.builds += 1;
        OldList {
            start: std::mem::replace(&mut self.start, start),
            nbr: std::mem::replace(&mut self.nbr, nbr),
            wall_start: std::mem::replace(&mut self.wall_start, wall_start),
            wall_ids: std::mem::replace(&mut self.wall_ids, wall_ids),
        }
    }

    /// Keeps a fresh reverse index if the list keeps one ([`Self::with_reverse`]).
    fn keep_reverse(&mut self, rev_start: Vec<u32>, rev_entry: Vec<u32>) {
        (self.rev_start, self.rev_entry) = if self.reverse { (rev_start, rev_entry) } else { (vec![], vec![]) };
    }

    /// Puts the list into a new numbering of the particles (`inv[old] = new`), in place: the same
    /// pairs and wall candidates, rows sorted again, so no rebuild is needed (the positions at
    /// the last build move with their particles). Returns where each entry came from, for the
    /// contact history.
    pub fn renumber(&mut self, inv: &[u32]) -> Renumbering {
        let n = inv.len();
        if self.start.len() != n + 1 {
            return Renumbering::default();
        }
        // each pair under its smaller new index (j > i again), noting the entries whose two
        // particles changed places
        let mut pairs: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(self.nbr.len());
        for i in 0..n {
            for e in self.start[i] as usize..self.start[i + 1] as usize {
                let (a, b) = (inv[i], inv[self.nbr[e] as usize]);
                pairs.push((a.min(b), a.max(b), e as u32, a > b));
            }
        }
        pairs.sort_unstable_by_key(|&(a, b, ..)| (a, b));
        let mut walls: Vec<(u32, u32, u32)> = Vec::with_capacity(self.wall_ids.len());
        #[allow(clippy::needless_range_loop)] // `i` indexes the rows too
        for i in 0..n {
            for g in self.wall_start[i] as usize..self.wall_start[i + 1] as usize {
                walls.push((inv[i], self.wall_ids[g], g as u32));
            }
        }
        walls.sort_unstable_by_key(|&(a, w, _)| (a, w));
        let rows = |keys: &mut dyn Iterator<Item = u32>| {
            let mut start = vec![0u32; n + 1];
            for a in keys {
                start[a as usize + 1] += 1;
            }
            for i in 0..n {
                start[i + 1] += start[i];
            }
            start
        };
        self.start = rows(&mut pairs.iter().map(|p| p.0));
        self.nbr = pairs.iter().map(|p| p.1).collect();
        let (rev_start, rev_entry) = reverse_index(&self.nbr, n);
        self.owner = owner_index(&self.start);
        (self.out_shift, self.block_slot) = slot_index(&self.start, &self.nbr);
        (self.cross_start, self.cross_slot) = cross_index(&self.start, &rev_start, &rev_entry, &self.owner, &self.out_shift);
        self.keep_reverse(rev_start, rev_entry);
        self.wall_start = rows(&mut walls.iter().map(|w| w.0));
        self.wall_ids = walls.iter().map(|w| w.1).collect();
        self.wall_owner = owner_index(&self.wall_start);
        self.special = special_index(&self.cross_start);
        if self.x_ref.len() == n {
            let mut x_ref = vec![V3::zeros(); n];
            for (old, &new) in inv.iter().enumerate() {
                x_ref[new as usize] = self.x_ref[old];
            }
            self.x_ref = x_ref;
        }
        Renumbering {
            src: pairs.iter().map(|p| p.2).collect(),
            flip: pairs.iter().map(|p| p.3).collect(),
            wall_src: walls.iter().map(|w| w.2).collect(),
        }
    }

    /// Number of pair entries.
    pub fn len(&self) -> usize {
        self.nbr.len()
    }

    /// The slot of entry e of particle i, a cross entry ([`Self::out_shift`]).
    #[inline(always)]
    pub fn slot(&self, i: usize, e: usize) -> usize {
        e - self.out_shift[i] as usize
    }

    /// True when the list holds no pairs.
    pub fn is_empty(&self) -> bool {
        self.nbr.is_empty()
    }

    /// For each new pair entry, the old entry of the same pair (or `u32::MAX`).
    pub fn carry_map(&self, old: &OldList) -> Vec<u32> {
        merge_map(&self.start, &self.nbr, &old.start, &old.nbr)
    }

    /// For each new wall-candidate slot, the old slot of the same particle and wall (or `u32::MAX`).
    pub fn wall_carry_map(&self, old: &OldList) -> Vec<u32> {
        merge_map(&self.wall_start, &self.wall_ids, &old.wall_start, &old.wall_ids)
    }
}

/// Where the entries of a renumbered list came from ([`NeighborList::renumber`]).
#[derive(Debug, Default)]
pub struct Renumbering {
    /// For each pair entry, the entry it was before.
    pub src: Vec<u32>,
    /// For each pair entry, true if its two particles changed places (p became n).
    pub flip: Vec<bool>,
    /// For each wall-candidate slot, the slot it was before.
    pub wall_src: Vec<u32>,
}

/// Particles per block of the contact kernel's pair pass: a pair within a block is summed there,
/// one reaching past it by the particle pass (the blocks fix the order of every sum, whatever
/// the thread count).
pub const PAIR_BLOCK: usize = 1024;

/// The slots of the entries whose partner j lies in a later [`PAIR_BLOCK`] than their particle
/// i, grouped by j in increasing order: the leading part of j's reverse entries, those before
/// the first entry of j's own block (`out_shift`: [`NeighborList::out_shift`]).
fn cross_index(start: &[u32], rev_start: &[u32], rev_entry: &[u32], owner: &[u32], out_shift: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let n = start.len().saturating_sub(1);
    let mut cross_start = Vec::with_capacity(n + 1);
    let mut cross_slot = Vec::new();
    cross_start.push(0u32);
    for j in 0..n {
        let block = start[j - j % PAIR_BLOCK];
        let rev = &rev_entry[rev_start[j] as usize..rev_start[j + 1] as usize];
        cross_slot.extend(rev.iter().take_while(|&&e| e < block).map(|&e| e - out_shift[owner[e as usize] as usize]));
        cross_start.push(cross_slot.len() as u32);
    }
    (cross_start, cross_slot)
}

/// The cross entries' slots ([`NeighborList::out_shift`], [`NeighborList::block_slot`]) of a
/// list with rows `start` (each sorted by partner) and partners `nbr`.
fn slot_index(start: &[u32], nbr: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let n = start.len().saturating_sub(1);
    let mut out_shift = Vec::with_capacity(n);
    let mut block_slot = Vec::with_capacity(n.div_ceil(PAIR_BLOCK) + 1);
    let mut slots = 0u32;
    for i in 0..n {
        if i % PAIR_BLOCK == 0 {
            block_slot.push(slots);
        }
        let end = ((i / PAIR_BLOCK + 1) * PAIR_BLOCK).min(n) as u32;
        let row = &nbr[start[i] as usize..start[i + 1] as usize];
        // the builds and the renumbering sort each row; a row that were not would put pairs of
        // the block among the cross entries' slots
        assert!(row.is_sorted(), "row {i} of the neighbour list is not sorted by partner");
        let first = start[i] + row.partition_point(|&j| j < end) as u32;
        out_shift.push(first - slots);
        slots += start[i + 1] - first;
    }
    block_slot.push(slots);
    (out_shift, block_slot)
}

/// The particle i of each entry of a list with rows `start`.
fn owner_index(start: &[u32]) -> Vec<u32> {
    let mut owner = Vec::with_capacity(start.last().map_or(0, |&m| m as usize));
    for (i, w) in start.windows(2).enumerate() {
        owner.extend(std::iter::repeat_n(i as u32, (w[1] - w[0]) as usize));
    }
    owner
}

/// The entries in which each particle is the partner j, grouped by j in increasing order.
fn reverse_index(nbr: &[u32], n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut rev_start = vec![0u32; n + 1];
    for &j in nbr {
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
    (rev_start, rev_entry)
}

/// Maps each entry of a CSR list (sorted within rows) to the same entry of an older list, by
/// merging row by row; `u32::MAX` where the older list lacks it.
fn merge_map(start: &[u32], ids: &[u32], old_start: &[u32], old_ids: &[u32]) -> Vec<u32> {
    let mut map = vec![u32::MAX; ids.len()];
    if old_start.len() != start.len() {
        return map;
    }
    for i in 0..start.len().saturating_sub(1) {
        let (mut a, ae) = (old_start[i] as usize, old_start[i + 1] as usize);
        for k in start[i] as usize..start[i + 1] as usize {
            let j = ids[k];
            while a < ae && old_ids[a] < j {
                a += 1;
            }
            if a < ae && old_ids[a] == j {
                map[k] = a as u32;
            }
        }
    }
    map
}

/// The particles with a cross-block entry ([`NeighborList::special`]).
fn special_index(cross_start: &[u32]) -> Vec<u32> {
    let n = cross_start.len().saturating_sub(1);
    (0..n).filter(|&i| cross_start[i] < cross_start[i + 1]).map(|i| i as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::walls::Geometry;

    /// The particles with a cross-block entry, from the lists themselves.
    fn special_by_definition(nl: &NeighborList) -> Vec<u32> {
        let n = nl.start.len() - 1;
        let mut crossing = vec![false; n];
        for i in 0..n {
            for e in nl.start[i]..nl.start[i + 1] {
                let j = nl.nbr[e as usize] as usize;
                if j / PAIR_BLOCK != i / PAIR_BLOCK {
                    crossing[j] = true;
                }
            }
        }
        (0..n).filter(|&i| crossing[i]).map(|i| i as u32).collect()
    }

    /// The cross entries' slots by definition: numbered in entry order; each block's slot range;
    /// each partner's slots in increasing order.
    #[allow(clippy::needless_range_loop)] // `e` indexes the list too
    fn slots_by_definition(nl: &NeighborList) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
        let n = nl.start.len() - 1;
        let (mut slot_of, mut block_slot, mut by_partner) = (vec![u32::MAX; nl.nbr.len()], vec![], vec![vec![]; n]);
        let mut next = 0;
        for i in 0..n {
            if i % PAIR_BLOCK == 0 {
                block_slot.push(next);
            }
            for e in nl.start[i] as usize..nl.start[i + 1] as usize {
                let j = nl.nbr[e] as usize;
                if j / PAIR_BLOCK != i / PAIR_BLOCK {
                    slot_of[e] = next;
                    by_partner[j].push(next);
                    next += 1;
                }
            }
        }
        block_slot.push(next);
        (slot_of, block_slot, by_partner.concat())
    }

    /// `out_shift`, `block_slot` and `cross_slot` against [`slots_by_definition`].
    fn check_slots(nl: &NeighborList) {
        let (slot_of, block_slot, cross_slot) = slots_by_definition(nl);
        assert_eq!(nl.block_slot, block_slot);
        assert_eq!(nl.cross_slot, cross_slot);
        for (e, &s) in slot_of.iter().enumerate().filter(|(_, s)| **s != u32::MAX) {
            assert_eq!(nl.slot(nl.owner[e] as usize, e), s as usize, "entry {e}");
        }
    }

    #[test]
    fn special_particles_and_cross_slots_after_builds_and_renumbering() {
        // 3000 particles in a box over a floor: three pair blocks, some particles near the floor
        let mut rng = Rng::new(3);
        let n = 3000;
        let pos: Vec<V3> = (0..n).map(|_| V3::new(rng.range(0.0, 0.04), rng.range(0.0, 0.04), rng.range(0.0, 0.02))).collect();
        let radius = vec![0.001; n];
        let floor = Wall::new("floor", Geometry::Plane, V3::zeros(), V3::new(0.0, 0.0, 1.0));
        let mut nl = NeighborList::new(0.0002);
        nl.build(&pos, &radius, &Domain::open(), &[floor], 0.0, &vec![false; n]);
        let expected = special_by_definition(&nl);
        assert!(expected.len() > 100 && expected.len() < n - 100, "a test with both kinds: {} special", expected.len());
        // some particles with a candidate wall but no cross-block pair, which are not special
        let walls_only = (0..n).filter(|&i| nl.wall_start[i] < nl.wall_start[i + 1] && expected.binary_search(&(i as u32)).is_err()).count();
        assert!(walls_only > 10 && !nl.cross_slot.is_empty(), "{walls_only} particles with walls alone");
        assert_eq!(nl.special, expected);
        check_slots(&nl);
        // a renumbering (reversed order) moves them with their particles
        let inv: Vec<u32> = (0..n as u32).rev().collect();
        nl.renumber(&inv);
        assert_eq!(nl.special, special_by_definition(&nl));
        check_slots(&nl);
    }
}
