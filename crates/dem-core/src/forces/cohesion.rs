//! Surface cohesion between particle pairs: van der Waals and simplified JKR.
//!
//! Van der Waals (the form Scheeres et al. 2010, Icarus 210, 968 use for asteroid regolith):
//!   F = A R* / (48 s^2),  s = max(gap, s_min),
//! attractive along the line of centres, with A the Hamaker constant, R* = s_p s_n / (s_p + s_n) the
//! reduced radius, gap = |r_p - r_n| - s_p - s_n and s_min the cut-off distance (about the
//! interatomic spacing). Touching or overlapping pairs feel the largest force, A R* / (48 s_min^2).
//! The force acts up to gap = `range` (default 1000 s_min, where it has fallen to 1e-6 of its
//! peak); its potential U(gap) = -A R* / 48 (1/s - 1/range) (linear in gap below s_min) is zero
//! at the range, so the energy observable includes it.
//!
//! Simplified JKR (LIGGGHTS' `cohesion sjkr`): an overlapping pair is pulled together with
//! F = k_c a_area, where a_area = pi a^2 is the area of the circle where the two spheres
//! intersect and k_c the cohesion energy density (J/m^3). It acts only while the spheres overlap;
//! its work is not in the energy observable.
//!
//! Forces are computed once per neighbour-list entry in parallel and summed per particle in
//! entry order, as the contact forces are: results do not depend on the thread count.

use crate::contact::kernel::split_chunks;
use crate::domain::Domain;
use crate::neighbor::{NeighborList, PAIR_BLOCK};
use crate::state::V3;
use rayon::prelude::*;

/// The `[cohesion]` settings.
#[derive(Clone, Copy, Debug, Default)]
pub struct CohesionConfig {
    /// Van der Waals: Hamaker constant A (J), cut-off s_min (m) and range (m).
    pub vdw: Option<(f64, f64, f64)>,
    /// Simplified JKR cohesion energy density, J/m^3.
    pub sjkr: Option<f64>,
}

impl CohesionConfig {
    /// Largest surface gap at which a force acts, m (0 for SJKR alone).
    pub fn range(&self) -> f64 {
        self.vdw.map_or(0.0, |v| v.2)
    }

    /// Magnitude of the attraction (N, towards each other) and its potential (J) at centre distance
    /// d between radii ri, rj; `None` out of range.
    #[inline(always)]
    pub fn pull(&self, d: f64, ri: f64, rj: f64) -> Option<(f64, f64)> {
        let gap = d - ri - rj;
        let mut out: Option<(f64, f64)> = None;
        if let Some((a, s_min, range)) = self.vdw {
            if gap < range {
                let c = a * ri * rj / (ri + rj) / 48.0;
                let s = gap.max(s_min);
                let f = c / (s * s);
                let u = -c * (1.0 / s - 1.0 / range) + if gap < s_min { f * (gap - s_min) } else { 0.0 };
                out = Some((f, u));
            }
        }
        if let Some(k) = self.sjkr {
            if gap < 0.0 && d > 0.0 {
                // radius^2 of the intersection circle of two spheres at distance d
                let a2 = ((d * d - (ri - rj).powi(2)) * ((ri + rj).powi(2) - d * d) / (4.0 * d * d)).max(0.0);
                let f = k * std::f64::consts::PI * a2;
                out = Some(out.map_or((f, 0.0), |(g, u)| (g + f, u)));
            }
        }
        out
    }
}

/// Cohesion forces over the neighbour list.
#[derive(Clone, Debug)]
pub struct Cohesion {
    /// Settings.
    pub cfg: CohesionConfig,
    out: Vec<V3>,
}

impl Cohesion {
    /// A cohesion pass with the given settings.
    pub fn new(cfg: CohesionConfig) -> Self {
        Cohesion { cfg, out: vec![] }
    }

    /// Adds the cohesive forces of every listed pair to `force`.
    ///
    /// As the contact pass: each task owns a block of [`PAIR_BLOCK`] particles and its entries; a
    /// pair inside the block adds its force to both particles at once, a pair reaching past the
    /// block leaves a record, in its slot, that a second pass adds to its partner
    /// (`NeighborList::cross_slot`, in entry order). The blocks do not depend on the thread count,
    /// so neither does any sum.
    pub fn add_forces(&mut self, pos: &[V3], radius: &[f64], domain: &Domain, nl: &NeighborList, force: &mut [V3]) {
        let n = pos.len();
        if nl.start.len() != n + 1 {
            return;
        }
        self.out.resize(nl.block_slot.last().map_or(0, |&s| s as usize), V3::zeros());
        let cfg = self.cfg;
        let range = cfg.range();
        let blocks = (0..n).step_by(PAIR_BLOCK).map(|c0| (c0, (c0 + PAIR_BLOCK).min(n)));
        let tasks: Vec<_> = blocks
            .clone()
            .zip(split_chunks(&mut self.out, nl.block_slot.windows(2).map(|w| (w[1] - w[0]) as usize)))
            .zip(split_chunks(&mut force[..n], blocks.map(|(c0, c1)| c1 - c0)))
            .map(|(((c0, c1), o), f)| (c0, c1, o, f))
            .collect();
        tasks.into_par_iter().for_each(|(c0, c1, o, f)| {
            // the block's first slot
            let slot0 = nl.block_slot[c0 / PAIR_BLOCK] as usize;
            for i in c0..c1 {
                for e in nl.start[i] as usize..nl.start[i + 1] as usize {
                    let j = nl.nbr[e] as usize;
                    let dx = domain.delta(&pos[i], &pos[j]);
                    // most listed pairs are out of range: no root for them (the margin keeps the
                    // test on the safe side of `pull`'s own)
                    let reach = radius[i] + radius[j] + range;
                    let fe = if dx.norm_squared() > reach * reach * (1.0 + 1e-9) {
                        V3::zeros()
                    } else {
                        let d = dx.norm();
                        match cfg.pull(d, radius[i], radius[j]) {
                            Some((p, _)) if d > 0.0 => dx * (-p / d),
                            _ => V3::zeros(),
                        }
                    };
                    f[i - c0] += fe;
                    if j < c1 {
                        f[j - c0] -= fe;
                    } else {
                        o[nl.slot(i, e) - slot0] = fe;
                    }
                }
            }
        });
        let out = &self.out;
        force[..n].par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, f)| {
            for &s in &nl.cross_slot[nl.cross_start[i] as usize..nl.cross_start[i + 1] as usize] {
                *f -= out[s as usize];
            }
        });
    }

    /// Potential energy of the cohesive pairs in the list, J.
    pub fn energy(&self, pos: &[V3], radius: &[f64], domain: &Domain, nl: &NeighborList) -> f64 {
        let n = pos.len();
        if nl.start.len() != n + 1 {
            return 0.0;
        }
        let mut u = 0.0;
        for i in 0..n {
            for e in nl.start[i] as usize..nl.start[i + 1] as usize {
                let j = nl.nbr[e] as usize;
                if let Some((_, du)) = self.cfg.pull(domain.delta(&pos[i], &pos[j]).norm(), radius[i], radius[j]) {
                    u += du;
                }
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vdw_force_is_minus_the_potential_gradient() {
        let c = CohesionConfig { vdw: Some((4.3e-20, 4e-10, 4e-7)), sjkr: None };
        let (ri, rj) = (1e-4, 2e-4);
        for gap in [-1e-6, 2e-10, 1e-9, 3e-8, 2e-7] {
            let d = ri + rj + gap;
            let h = 1e-13;
            let (f, _) = c.pull(d, ri, rj).unwrap();
            let du = (c.pull(d + h, ri, rj).unwrap().1 - c.pull(d - h, ri, rj).unwrap().1) / (2.0 * h);
            assert!((du - f).abs() < 1e-5 * f, "gap {gap}: dU/dd = {du:e}, F = {f:e}");
        }
        assert!(c.pull(ri + rj + 4.1e-7, ri, rj).is_none());
    }

    #[test]
    fn sjkr_pulls_with_the_intersection_area() {
        // equal spheres overlapping by x: the intersection circle has a^2 = r x - x^2 / 4
        let k = 2.0e5;
        let c = CohesionConfig { vdw: None, sjkr: Some(k) };
        let r = 1e-3;
        for x in [1e-7, 1e-5, 1e-4] {
            let (f, u) = c.pull(2.0 * r - x, r, r).unwrap();
            let expect = k * std::f64::consts::PI * (r * x - x * x / 4.0);
            assert!((f - expect).abs() < 1e-9 * expect, "overlap {x}: {f:e} vs {expect:e}");
            assert_eq!(u, 0.0);
        }
        assert!(c.pull(2.0 * r + 1e-9, r, r).is_none(), "no pull once apart");
    }
}
