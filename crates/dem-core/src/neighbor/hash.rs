//! Uniform grid ("spatial hash") build of the half neighbour list.

use crate::domain::Domain;
use crate::state::V3;
use rayon::prelude::*;

/// Particles per parallel task in the build. 512 against 2048 (five tasks for 10^4 particles,
/// which two threads split three to two): the settle scene's neighbour stage on two threads
/// 0.94-1.06 s against 1.04-1.10 s (three runs each), on one the same (the list is the same).
const CHUNK: usize = 512;

/// Builds the half list of pairs (i < j) with |r_i - r_j| < s_i + s_j + skin.
///
/// Cells are at least 2 s_max + skin wide, so every such pair lies in the same or adjacent cells;
/// this holds for any radius mix. Cost is O(N) for bounded density. Open axes use the particles'
/// bounding box; past 8 N cells (particles spread far apart) the cells are hashed into 2 N
/// buckets, so memory stays O(N) and the cells stay small.
/// Particles flagged in `skip` (removed ones) take part in no pair.
pub fn build_half_list(pos: &[V3], radius: &[f64], domain: &Domain, skin: f64, skip: Option<&[bool]>) -> (Vec<u32>, Vec<u32>) {
    let skipped = |i: usize| skip.is_some_and(|s| s[i]);
    let n = pos.len();
    if n == 0 {
        return (vec![0], vec![]);
    }
    let r_max = radius.iter().cloned().fold(0.0, f64::max);
    let h = (2.0 * r_max + skin).max(f64::MIN_POSITIVE);
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for x in pos {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    for k in 0..3 {
        if domain.periodic[k] {
            lo[k] = domain.min[k];
            hi[k] = domain.max[k];
        }
    }
    let ext = hi - lo;
    // cells of side h >= 2 s_max + skin; a dense grid while it has at most 8 N cells, else the
    // cells are hashed into 2 N buckets (a tall, dilute gas keeps small cells)
    let mut dims = [1u64; 3];
    let mut size = [1.0f64; 3];
    for k in 0..3 {
        let mut d = (ext[k] / h).floor().clamp(1.0, 1e15) as u64;
        if domain.periodic[k] && d < 3 {
            d = 1; // fewer than three cells: one cell, so no pair is found twice
        }
        dims[k] = d;
        size[k] = if ext[k] > 0.0 { ext[k] / d as f64 } else { 1.0 };
    }
    let dense = (dims[0] as f64) * (dims[1] as f64) * (dims[2] as f64) <= (8 * n).max(64) as f64;
    let nbucket = if dense { (dims[0] * dims[1] * dims[2]) as usize } else { (2 * n).next_power_of_two() };
    let cell_of = |x: &V3| -> [u64; 3] {
        let mut c = [0u64; 3];
        for k in 0..3 {
            let f = ((x[k] - lo[k]) / size[k]).floor();
            c[k] = if f <= 0.0 { 0 } else { (f as u64).min(dims[k] - 1) };
        }
        c
    };
    let bucket = |c: [u64; 3]| -> usize {
        if dense {
            ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as usize
        } else {
            let h = c[0].wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ c[1].wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ c[2].wrapping_mul(0x1656_67B1_9E37_79F9);
            ((h ^ (h >> 29)) as usize) & (nbucket - 1)
        }
    };
    let cell: Vec<u32> = pos.par_iter().with_min_len(4096).map(|x| bucket(cell_of(x)) as u32).collect();
    // counting sort: particles of each bucket in increasing index order
    let mut cstart = vec![0u32; nbucket + 1];
    for &c in &cell {
        cstart[c as usize + 1] += 1;
    }
    for c in 0..nbucket {
        cstart[c + 1] += cstart[c];
    }
    let mut fill = cstart.clone();
    let mut sorted = vec![0u32; n];
    for (i, &c) in cell.iter().enumerate() {
        sorted[fill[c as usize] as usize] = i as u32;
        fill[c as usize] += 1;
    }
    // the particles' positions and radii in cell order: a cell's particles are then read in one
    // sweep, not each through `sorted` into `pos` and `radius`
    let by_cell: Vec<[f64; 4]> = sorted
        .par_iter()
        .with_min_len(4096)
        .map(|&j| {
            let (x, r) = (pos[j as usize], radius[j as usize]);
            [x.x, x.y, x.z, r]
        })
        .collect();
    let offsets = |k: usize| -> &'static [i64] {
        if dims[k] == 1 {
            &[0]
        } else {
            &[-1, 0, 1]
        }
    };
    // a dense grid open along x: each row of three cells is one run of particles (the list is
    // the same: each particle's entries are sorted below)
    let rows = dense && !domain.periodic[0];
    let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ch| {
            let (i0, i1) = (ch * CHUNK, ((ch + 1) * CHUNK).min(n));
            let mut counts = Vec::with_capacity(i1 - i0);
            let mut list = Vec::with_capacity((i1 - i0) * 8);
            for i in i0..i1 {
                let before = list.len();
                if skipped(i) {
                    counts.push(0);
                    continue;
                }
                let c = cell_of(&pos[i]);
                // the runs of the cell order that hold the neighbouring cells' particles
                let mut runs = [(0u32, 0u32); 27];
                let mut nruns = 0;
                // hashed cells: two neighbouring cells may share a bucket; scan each bucket once
                let mut seen = [usize::MAX; 27];
                let mut nseen = 0;
                for &dz in offsets(2) {
                    let Some(z) = shift(c[2], dz, dims[2], domain.periodic[2]) else {
                        continue;
                    };
                    for &dy in offsets(1) {
                        let Some(y) = shift(c[1], dy, dims[1], domain.periodic[1]) else {
                            continue;
                        };
                        if rows {
                            // the dense grid's neighbouring cells along x are consecutive buckets,
                            // so their particles one run
                            let row = bucket([0, y, z]);
                            let (x0, x1) = (c[0].saturating_sub(1) as usize, (c[0] + 1).min(dims[0] - 1) as usize);
                            runs[nruns] = (cstart[row + x0], cstart[row + x1 + 1]);
                            nruns += 1;
                            continue;
                        }
                        for &dx in offsets(0) {
                            let Some(x) = shift(c[0], dx, dims[0], domain.periodic[0]) else {
                                continue;
                            };
                            let f = bucket([x, y, z]);
                            if !dense {
                                if seen[..nseen].contains(&f) {
                                    continue;
                                }
                                seen[nseen] = f;
                                nseen += 1;
                            }
                            runs[nruns] = (cstart[f], cstart[f + 1]);
                            nruns += 1;
                        }
                    }
                }
                // the particle at place k of the cell order is a partner if it is near and comes
                // after i (one branch on both, seldom taken, so well guessed)
                let (xi, ri) = (pos[i], radius[i]);
                for &(a, b) in &runs[..nruns] {
                    for k in a as usize..b as usize {
                        let (j, p) = (sorted[k], &by_cell[k]);
                        let cut = ri + p[3] + skin;
                        let near = domain.delta(&xi, &V3::new(p[0], p[1], p[2])).norm_squared() < cut * cut;
                        if near & (j as usize > i) && !skipped(j as usize) {
                            list.push(j);
                        }
                    }
                }
                list[before..].sort_unstable();
                counts.push((list.len() - before) as u32);
            }
            (counts, list)
        })
        .collect();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    let total: usize = chunks.iter().map(|c| c.1.len()).sum();
    let mut nbr = Vec::with_capacity(total);
    for (counts, list) in chunks {
        for c in counts {
            start.push(start.last().unwrap() + c);
        }
        nbr.extend_from_slice(&list);
    }
    (start, nbr)
}

/// Neighbouring cell index along one axis, wrapped on periodic axes, `None` past an open edge.
#[inline]
fn shift(c: u64, d: i64, dim: u64, periodic: bool) -> Option<u64> {
    let v = c as i64 + d;
    if v >= 0 && (v as u64) < dim {
        Some(v as u64)
    } else if periodic {
        Some(v.rem_euclid(dim as i64) as u64)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute(pos: &[V3], radius: &[f64], domain: &Domain, skin: f64) -> Vec<(u32, u32)> {
        let mut v = vec![];
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let cut = radius[i] + radius[j] + skin;
                if domain.delta(&pos[i], &pos[j]).norm_squared() < cut * cut {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn pairs(start: &[u32], nbr: &[u32]) -> Vec<(u32, u32)> {
        let mut v = vec![];
        for i in 0..start.len() - 1 {
            for k in start[i]..start[i + 1] {
                v.push((i as u32, nbr[k as usize]));
            }
        }
        v
    }

    #[test]
    fn matches_brute_force_polydisperse_ratio_10() {
        let mut rng = Rng::new(7);
        let n = 1500;
        let pos: Vec<V3> = (0..n).map(|_| V3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.2).collect();
        let radius: Vec<f64> = (0..n).map(|i| if i % 50 == 0 { 0.02 } else { 0.002 }).collect();
        let open = Domain::open();
        let (s, nb) = build_half_list(&pos, &radius, &open, 0.001, None);
        assert_eq!(pairs(&s, &nb), brute(&pos, &radius, &open, 0.001));
    }

    #[test]
    fn matches_brute_force_when_cells_are_hashed() {
        // a tall, dilute column with a dense floor layer: far more cells than 8 N, so hashed
        let mut rng = Rng::new(9);
        let n = 2000;
        let pos: Vec<V3> = (0..n)
            .map(|i| {
                let z = if i % 2 == 0 { rng.range(0.0, 0.02) } else { rng.range(0.0, 50.0) };
                V3::new(rng.range(0.0, 0.3), rng.range(0.0, 0.3), z)
            })
            .collect();
        let radius: Vec<f64> = (0..n).map(|_| rng.range(0.002, 0.004)).collect();
        let open = Domain::open();
        let (s, nb) = build_half_list(&pos, &radius, &open, 0.001, None);
        assert_eq!(pairs(&s, &nb), brute(&pos, &radius, &open, 0.001));
        // and periodic in x, y
        let d = Domain::new(V3::zeros(), V3::new(0.3, 0.3, 50.0), [true, true, false]);
        let (s, nb) = build_half_list(&pos, &radius, &d, 0.001, None);
        assert_eq!(pairs(&s, &nb), brute(&pos, &radius, &d, 0.001));
    }

    #[test]
    fn matches_brute_force_periodic() {
        let mut rng = Rng::new(8);
        let n = 1200;
        let d = Domain::new(V3::zeros(), V3::new(0.1, 0.07, 0.05), [true, true, false]);
        let pos: Vec<V3> = (0..n).map(|_| V3::new(rng.range(0.0, 0.1), rng.range(0.0, 0.07), rng.range(0.0, 0.05))).collect();
        let radius: Vec<f64> = (0..n).map(|_| rng.range(0.001, 0.004)).collect();
        let (s, nb) = build_half_list(&pos, &radius, &d, 0.002, None);
        assert_eq!(pairs(&s, &nb), brute(&pos, &radius, &d, 0.002));
        // a thin periodic axis (fewer than three cells) too
        let thin = Domain::new(V3::zeros(), V3::new(0.1, 0.012, 0.05), [true, true, false]);
        let pos2: Vec<V3> = pos.iter().map(|x| V3::new(x[0], x[1] * 0.012 / 0.07, x[2])).collect();
        let (s, nb) = build_half_list(&pos2, &radius, &thin, 0.002, None);
        assert_eq!(pairs(&s, &nb), brute(&pos2, &radius, &thin, 0.002));
        // open along x (the rows of cells) and periodic along y and z; and one cell wide along x
        let yz = Domain::new(V3::zeros(), V3::new(0.1, 0.07, 0.05), [false, true, true]);
        let (s, nb) = build_half_list(&pos, &radius, &yz, 0.002, None);
        assert_eq!(pairs(&s, &nb), brute(&pos, &radius, &yz, 0.002));
        let pos3: Vec<V3> = pos.iter().map(|x| V3::new(x[0] * 0.005 / 0.1, x[1], x[2])).collect();
        let (s, nb) = build_half_list(&pos3, &radius, &yz, 0.002, None);
        assert_eq!(pairs(&s, &nb), brute(&pos3, &radius, &yz, 0.002));
    }
}
