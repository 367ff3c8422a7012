//! Newtonian self-gravity: a Barnes-Hut octree with quadrupole moments, or direct summation.
//!
//! Plummer softening eps: a particle at distance r of a mass m feels G m r / (r^2 + eps^2)^(3/2).
//! eps = 0 (the default) is exact for non-overlapping uniform spheres, which attract as points.
//!
//! The tree (built in parallel: keys, sort, and the subtrees of large cells): particles are
//! sorted by the Morton key of their position in the bounding cube
//! (21 bits per axis; ties broken by index, so the order is unique), and cells are the runs of
//! sorted particles that share a key prefix. Cells are stored depth-first; each keeps the index
//! just past its subtree (`next`), so the walk needs no stack. A cell of side l whose centre of
//! mass lies delta from its geometric centre is accepted for a particle at distance r from the
//! centre of mass when r > l / theta + delta (Salmon & Warren 1994: the bound stays safe when
//! the mass sits in a corner); it then acts through its mass and traceless quadrupole
//! Q = sum m (3 d d^T - |d|^2 1) (softened monopole, unsoftened quadrupole). Otherwise its
//! children are visited, and a leaf (at most [`LEAF`] particles) is summed directly.
//!
//! Each particle's force is summed in a fixed order, independently of the others: results do not
//! depend on the thread count.

use crate::state::V3;
use rayon::prelude::*;

/// Largest number of particles in a leaf cell.
pub const LEAF: usize = 8;
const BITS: u32 = 21;

/// How the force is summed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Barnes-Hut octree, O(N log N).
    Tree,
    /// Every pair, O(N^2): the reference.
    Direct,
}

/// The `[self-gravity]` settings.
#[derive(Clone, Copy, Debug)]
pub struct GravityConfig {
    /// Gravitational constant, m^3 kg^-1 s^-2.
    pub g: f64,
    /// Opening angle.
    pub theta: f64,
    /// Plummer softening length, m.
    pub softening: f64,
    /// Tree or direct summation.
    pub method: Method,
}

#[derive(Clone, Copy, Debug, Default)]
struct Cell {
    com: V3,
    mass: f64,
    /// Traceless quadrupole xx, xy, xz, yy, yz, zz.
    quad: [f64; 6],
    /// Squared acceptance distance (l / theta + delta)^2.
    open2: f64,
    /// Sorted-particle range.
    lo: u32,
    hi: u32,
    /// Index past this cell's subtree.
    next: u32,
    leaf: bool,
}

/// Self-gravity accelerations and potentials.
#[derive(Clone, Debug)]
pub struct SelfGravity {
    /// Settings.
    pub cfg: GravityConfig,
    cells: Vec<Cell>,
    order: Vec<u32>,
    /// Sorted positions and masses (the tree's particles, in key order).
    sx: Vec<V3>,
    sm: Vec<f64>,
    /// Potential per particle slot from the last evaluation, J/kg.
    pub phi: Vec<f64>,
    /// Cell-particle and particle-particle interactions in the last evaluation.
    pub interactions: u64,
}

impl SelfGravity {
    /// An evaluator with no tree yet.
    pub fn new(cfg: GravityConfig) -> Self {
        SelfGravity { cfg, cells: vec![], order: vec![], sx: vec![], sm: vec![], phi: vec![], interactions: 0 }
    }

    /// Adds each particle's self-gravity force (m a) to `force` and stores the potentials.
    /// Particles flagged in `skip` neither attract nor feel gravity.
    pub fn add_forces(&mut self, pos: &[V3], mass: &[f64], skip: &[bool], force: &mut [V3]) {
        let n = pos.len();
        self.phi.resize(n, 0.0);
        let eps2 = self.cfg.softening * self.cfg.softening;
        let g = self.cfg.g;
        match self.cfg.method {
            Method::Direct => {
                self.sx = (0..n).filter(|&i| !skip[i]).map(|i| pos[i]).collect();
                self.sm = (0..n).filter(|&i| !skip[i]).map(|i| mass[i]).collect();
                let (sx, sm) = (&self.sx, &self.sm);
                force.par_iter_mut().zip(self.phi.par_iter_mut()).enumerate().with_min_len(64).for_each(|(i, (f, phi))| {
                    if skip[i] {
                        *phi = 0.0;
                        return;
                    }
                    let (mut a, mut p) = (V3::zeros(), 0.0);
                    for (y, &m) in sx.iter().zip(sm) {
                        point(&pos[i], y, m, eps2, &mut a, &mut p);
                    }
                    *f += a * (g * mass[i]);
                    *phi = g * p;
                });
                self.interactions = (self.sx.len() * self.sx.len()) as u64;
            }
            Method::Tree => {
                self.build(pos, mass, skip);
                let this = &*self;
                // walk in key order: neighbours in the sort visit the same cells, which stay in cache
                let res: Vec<(V3, f64, u64)> = this.sx.par_iter().with_min_len(64).map(|x| this.walk(x, eps2)).collect();
                self.interactions = res.iter().map(|r| r.2).sum();
                self.phi.iter_mut().for_each(|p| *p = 0.0);
                for (&i, (a, p, _)) in self.order.iter().zip(res) {
                    let i = i as usize;
                    force[i] += a * (g * mass[i]);
                    self.phi[i] = g * p;
                }
            }
        }
    }

    /// Gravitational potential energy 1/2 sum m_i phi_i of the last evaluation, J.
    pub fn energy(&self, mass: &[f64]) -> f64 {
        0.5 * self.phi.iter().zip(mass).map(|(p, m)| p * m).sum::<f64>()
    }

    /// Gravitational potential energy of the given state, evaluated afresh (the same method), J.
    pub fn energy_of(&self, pos: &[V3], mass: &[f64], skip: &[bool]) -> f64 {
        let mut g = SelfGravity::new(self.cfg);
        let mut scratch = vec![V3::zeros(); pos.len()];
        g.add_forces(pos, mass, skip, &mut scratch);
        g.energy(mass)
    }

    /// Builds the octree over the particles not skipped.
    fn build(&mut self, pos: &[V3], mass: &[f64], skip: &[bool]) {
        let idx: Vec<u32> = (0..pos.len() as u32).filter(|&i| !skip[i as usize]).collect();
        self.cells.clear();
        if idx.is_empty() {
            self.order = idx;
            self.sx.clear();
            self.sm.clear();
            return;
        }
        let (lo, hi) = idx
            .iter()
            .fold((V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)), |(lo, hi), &i| (lo.inf(&pos[i as usize]), hi.sup(&pos[i as usize])));
        let side = (hi - lo).max().max(f64::MIN_POSITIVE) * (1.0 + 1e-12);
        let scale = (1u64 << BITS) as f64 / side;
        let mut keyed: Vec<(u64, u32)> = idx
            .par_iter()
            .map(|&i| {
                let d = (pos[i as usize] - lo) * scale;
                let c = |x: f64| (x.max(0.0) as u64).min((1 << BITS) - 1);
                (morton(c(d.x), c(d.y), c(d.z)), i)
            })
            .collect();
        keyed.par_sort_unstable(); // (key, index) pairs are unique: the order is too
        self.order = keyed.iter().map(|k| k.1).collect();
        self.sx = self.order.iter().map(|&i| pos[i as usize]).collect();
        self.sm = self.order.iter().map(|&i| mass[i as usize]).collect();
        let keys: Vec<u64> = keyed.iter().map(|k| k.0).collect();
        self.cells = build_cell(&keys, &self.sx, &self.sm, 0, keys.len(), BITS, lo, side, self.cfg.theta);
    }

    /// Acceleration / G, potential / G and interaction count at x (a particle exactly at x is
    /// skipped: it is the particle itself).
    fn walk(&self, x: &V3, eps2: f64) -> (V3, f64, u64) {
        let (mut a, mut p, mut count) = (V3::zeros(), 0.0, 0u64);
        let mut k = 0usize;
        while k < self.cells.len() {
            let c = &self.cells[k];
            let d = x - c.com;
            let r2 = d.norm_squared();
            if r2 > c.open2 {
                multipole(c, &d, r2, eps2, &mut a, &mut p);
                count += 1;
                k = c.next as usize;
            } else if c.leaf {
                for j in c.lo as usize..c.hi as usize {
                    point(x, &self.sx[j], self.sm[j], eps2, &mut a, &mut p);
                }
                count += (c.hi - c.lo) as u64;
                k = c.next as usize;
            } else {
                k += 1;
            }
        }
        (a, p, count)
    }
}

/// Adds the pull of a point mass m at y on x (acceleration / G, potential / G); skips y == x.
#[inline(always)]
fn point(x: &V3, y: &V3, m: f64, eps2: f64, a: &mut V3, p: &mut f64) {
    let d = y - x;
    let r2 = d.norm_squared();
    if r2 == 0.0 {
        return;
    }
    let s2 = r2 + eps2;
    let inv = 1.0 / s2.sqrt();
    *a += d * (m * inv * inv * inv);
    *p -= m * inv;
}

/// Adds a cell's monopole (softened) and quadrupole pull; d = x - com.
#[inline(always)]
fn multipole(c: &Cell, d: &V3, r2: f64, eps2: f64, a: &mut V3, p: &mut f64) {
    let inv = 1.0 / (r2 + eps2).sqrt();
    *a -= d * (c.mass * inv * inv * inv);
    *p -= c.mass * inv;
    let q = &c.quad;
    let qd = V3::new(q[0] * d.x + q[1] * d.y + q[2] * d.z, q[1] * d.x + q[3] * d.y + q[4] * d.z, q[2] * d.x + q[4] * d.y + q[5] * d.z);
    let dqd = d.dot(&qd);
    let ir2 = 1.0 / r2;
    let ir5 = ir2 * ir2 * r2.sqrt().recip();
    // phi = -1/2 d.Q.d / r^5, a = -grad phi = Q d / r^5 - 5/2 (d.Q.d) d / r^7
    *p -= 0.5 * dqd * ir5;
    *a += qd * ir5 - d * (2.5 * dqd * ir5 * ir2);
}

/// Spreads the low 21 bits of x to every third bit.
fn spread(mut x: u64) -> u64 {
    x &= 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// Morton (Z-order) key of a cell: the bits of its three 21-bit coordinates interleaved (also
/// the last step of the particles' Hilbert key for their renumbering, [`crate::Simulation`]).
pub(crate) fn morton(x: u64, y: u64, z: u64) -> u64 {
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// Subtrees with more particles than this are built in parallel.
const PAR_BUILD: usize = 4096;

/// The cell of sorted particles lo..hi (sharing their key above `level` bits, in the cube of
/// corner `corner` and side `side`) and its subtree, depth-first, with `next` indices relative to
/// the returned vector. Large cells build their children in parallel; the layout is the same
/// for any thread count.
#[allow(clippy::too_many_arguments)]
fn build_cell(keys: &[u64], x: &[V3], m: &[f64], lo: usize, hi: usize, level: u32, corner: V3, side: f64, theta: f64) -> Vec<Cell> {
    let mass: f64 = m[lo..hi].iter().sum();
    let com = if mass > 0.0 { (lo..hi).fold(V3::zeros(), |s, j| s + x[j] * m[j]) / mass } else { x[lo] };
    let mut quad = [0.0; 6];
    for j in lo..hi {
        let d = x[j] - com;
        let r2 = d.norm_squared();
        let mj = m[j];
        quad[0] += mj * (3.0 * d.x * d.x - r2);
        quad[1] += mj * 3.0 * d.x * d.y;
        quad[2] += mj * 3.0 * d.x * d.z;
        quad[3] += mj * (3.0 * d.y * d.y - r2);
        quad[4] += mj * 3.0 * d.y * d.z;
        quad[5] += mj * (3.0 * d.z * d.z - r2);
    }
    let delta = (com - (corner + V3::repeat(0.5 * side))).norm();
    let open = side / theta + delta;
    let leaf = hi - lo <= LEAF || level == 0;
    let mut out = vec![Cell { com, mass, quad, open2: open * open, lo: lo as u32, hi: hi as u32, next: 1, leaf }];
    if !leaf {
        let shift = 3 * (level - 1);
        let half = 0.5 * side;
        // the children: runs of equal octant digit
        let mut kids = Vec::with_capacity(8);
        let mut a = lo;
        while a < hi {
            let oct = (keys[a] >> shift) & 7;
            let b = a + keys[a..hi].partition_point(|k| (k >> shift) & 7 == oct);
            let off = V3::new((oct & 1) as f64, ((oct >> 1) & 1) as f64, ((oct >> 2) & 1) as f64) * half;
            kids.push((a, b, corner + off));
            a = b;
        }
        let build = |&(a, b, c): &(usize, usize, V3)| build_cell(keys, x, m, a, b, level - 1, c, half, theta);
        let subtrees: Vec<Vec<Cell>> = if hi - lo > PAR_BUILD { kids.par_iter().map(build).collect() } else { kids.iter().map(build).collect() };
        for sub in subtrees {
            let base = out.len() as u32;
            out.extend(sub.into_iter().map(|mut c| {
                c.next += base;
                c
            }));
        }
        out[0].next = out.len() as u32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 0, 0), 0b1001);
        assert_eq!(morton((1 << 21) - 1, 0, 0), 0x1249_2492_4924_9249);
    }
}
