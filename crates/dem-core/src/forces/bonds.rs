//! Bonds: the talk's weak cohesion, Hooke's-law springs between nearby particles.
//!
//! A pair whose surfaces are closer than the capture distance is bonded (at the start, or when it
//! first comes that close, as the scene says); the bond's rest length L0 is the centre distance
//! then. A bond of radius r_b = `radius-ratio` x the smaller particle radius and cross-section
//! A = pi r_b^2 has normal stiffness k_N = E A / L0 and tangential stiffness k_T = G A / L0 with
//! G = E / (2 (1 + nu)); dashpots C = 2 zeta sqrt(k mu) for the damping ratio zeta. With n the unit
//! vector from the second particle to the first and d the centre distance, the force on the first
//! particle is
//!   F = -k_N (d - L0) n - C_N (u.n) n - k_T S - C_T u_T,
//! where u is the relative velocity of the bond point (which splits d in the ratio of the radii),
//! u_T its tangential part and S the tangential spring, kept in the tangent plane and stretched each step by
//! the bond point's tangential motion (the half-step velocities of the leapfrog; the dashpots see
//! the predicted full-step ones). The torques follow the contact rule M = -l (n x F_T) on each side, so momentum
//! and angular momentum are conserved bond by bond. The bond breaks for good when its tensile strain
//! (d - L0) / L0 exceeds `max-strain`. Bonds carry no bending or twisting moment.
//!
//! Bond forces are computed in parallel, one per bond, then summed per particle in bond order:
//! results do not depend on the thread count.

use super::ExtraCtx;
use crate::domain::Domain;
use crate::state::V3;
use rayon::prelude::*;

/// When bonds form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formation {
    /// Between the pairs within the capture distance at the start only.
    Start,
    /// Also whenever a pair first comes within the capture distance.
    Contact,
}

/// The `[bonds]` settings.
#[derive(Clone, Copy, Debug)]
pub struct BondConfig {
    /// When bonds form.
    pub form: Formation,
    /// Largest surface gap that bonds, m.
    pub capture: f64,
    /// Young's modulus of the bond material, Pa.
    pub young: f64,
    /// Poisson ratio (sets the shear modulus).
    pub poisson: f64,
    /// Bond radius over the smaller particle radius.
    pub radius_ratio: f64,
    /// Damping ratio of the bond dashpots.
    pub damping_ratio: f64,
    /// Tensile strain at which a bond breaks.
    pub max_strain: f64,
}

impl BondConfig {
    /// k_N / mu of a bond between two touching spheres of the smallest radius and mass: the
    /// fastest bond oscillation the scene can have (used by the automatic time step), 1/s^2.
    pub fn max_rate2(&self, r_min: f64, m_min: f64) -> f64 {
        let (kn, _) = self.stiffness(r_min, r_min, 2.0 * r_min);
        kn / (0.5 * m_min)
    }

    /// (k_N, k_T) of a bond of rest length l0 between radii ri, rj.
    pub fn stiffness(&self, ri: f64, rj: f64, l0: f64) -> (f64, f64) {
        let rb = self.radius_ratio * ri.min(rj);
        let area = std::f64::consts::PI * rb * rb;
        let kn = self.young * area / l0;
        (kn, kn / (2.0 * (1.0 + self.poisson)))
    }
}

/// One bond.
#[derive(Clone, Copy, Debug)]
pub struct Bond {
    /// Particle slots, i < j.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Rest length, m.
    pub l0: f64,
    kn: f64,
    kt: f64,
    cn: f64,
    ct: f64,
    /// Tangential spring, m.
    pub s: V3,
    /// Broken for good.
    pub broken: bool,
}

#[derive(Clone, Copy, Default, Debug)]
struct BondOut {
    f: V3,
    ti: V3,
    tj: V3,
}

/// Every bond of a simulation.
#[derive(Clone, Debug)]
pub struct Bonds {
    /// Settings.
    pub cfg: BondConfig,
    /// The bonds, in order of formation.
    pub list: Vec<Bond>,
    /// Bonds broken so far.
    pub broken: u64,
    /// Bonds of each particle slot (indices into `list`, increasing).
    of: Vec<Vec<u32>>,
    out: Vec<BondOut>,
}

impl Bonds {
    /// No bonds yet.
    pub fn new(cfg: BondConfig, n: usize) -> Self {
        Bonds { cfg, list: vec![], broken: 0, of: vec![vec![]; n], out: vec![] }
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.list.iter().filter(|b| !b.broken).count()
    }

    fn bonded(&self, i: usize, j: usize) -> bool {
        self.of[i].iter().any(|&b| {
            let b = &self.list[b as usize];
            b.i as usize == j || b.j as usize == j
        })
    }

    /// Bonds every listed pair (i < j) closer than the capture distance and not bonded before.
    pub fn form(&mut self, c: &ExtraCtx) {
        let nl = c.nl;
        let cap = self.cfg.capture;
        let n = c.pos.len();
        let candidates: Vec<(u32, u32, f64)> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .flat_map_iter(|i| {
                (nl.start[i] as usize..nl.start[i + 1] as usize).filter_map(move |e| {
                    let j = nl.nbr[e] as usize;
                    if c.removed[i] || c.removed[j] {
                        return None;
                    }
                    let d = c.domain.delta(&c.pos[i], &c.pos[j]).norm();
                    (d - c.radius[i] - c.radius[j] <= cap).then_some((i as u32, j as u32, d))
                })
            })
            .collect();
        for (i, j, d) in candidates {
            if self.bonded(i as usize, j as usize) {
                continue;
            }
            let (ri, rj) = (c.radius[i as usize], c.radius[j as usize]);
            let (kn, kt) = self.cfg.stiffness(ri, rj, d);
            let (mi, mj) = (c.mass[i as usize], c.mass[j as usize]);
            let mu = mi * mj / (mi + mj);
            let z = self.cfg.damping_ratio;
            let k = self.list.len() as u32;
            self.list.push(Bond {
                i,
                j,
                l0: d,
                kn,
                kt,
                cn: 2.0 * z * (kn * mu).sqrt(),
                ct: 2.0 * z * (kt * mu).sqrt(),
                s: V3::zeros(),
                broken: false,
            });
            self.of[i as usize].push(k);
            self.of[j as usize].push(k);
        }
    }

    /// Bond forces at the current state, added to `force` and `torque`; with dt > 0 the springs
    /// are stretched and bonds past the strain limit break (after this step's force).
    pub fn add_forces(&mut self, c: &ExtraCtx, force: &mut [V3], torque: &mut [V3]) {
        self.out.resize(self.list.len(), BondOut::default());
        let max_strain = self.cfg.max_strain;
        let newly: u64 = self
            .list
            .par_iter_mut()
            .zip(self.out.par_iter_mut())
            .with_min_len(1024)
            .map(|(b, o)| {
                let (i, j) = (b.i as usize, b.j as usize);
                if b.broken || c.removed[i] || c.removed[j] {
                    *o = BondOut::default();
                    let fresh = !b.broken;
                    b.broken = true;
                    return fresh as u64;
                }
                let dx = c.domain.delta(&c.pos[i], &c.pos[j]);
                let d = dx.norm();
                let n = if d > 0.0 { dx / d } else { V3::z() };
                let (ri, rj) = (c.radius[i], c.radius[j]);
                let (li, lj) = (d * ri / (ri + rj), d * rj / (ri + rj));
                let bond_point = |v: &[V3], w: &[V3]| v[i] - v[j] + n.cross(&w[i]) * li + n.cross(&w[j]) * lj;
                let u = bond_point(c.vel, c.omega);
                let un = u.dot(&n);
                let ut = u - n * un;
                // keep the spring in the current tangent plane (its length kept), then stretch it
                // by the motion of the bond point over the step
                let s_len = b.s.norm();
                let sp = b.s - n * b.s.dot(&n);
                let sp_len = sp.norm();
                let moved = bond_point(c.vel_half, c.omega_half);
                b.s = if sp_len > 0.0 { sp * (s_len / sp_len) } else { V3::zeros() } + (moved - n * moved.dot(&n)) * c.dt;
                let ft = -b.s * b.kt - ut * b.ct;
                let f = n * (-b.kn * (d - b.l0) - b.cn * un) + ft;
                let nxft = n.cross(&ft);
                *o = BondOut { f, ti: -nxft * li, tj: -nxft * lj };
                if c.dt > 0.0 && (d - b.l0) / b.l0 > max_strain {
                    b.broken = true;
                    return 1;
                }
                0
            })
            .sum();
        self.broken += newly;
        let (list, out) = (&self.list, &self.out);
        self.of.par_iter().zip(force.par_iter_mut().zip(torque.par_iter_mut())).with_min_len(1024).enumerate().for_each(|(p, (bonds, (f, t)))| {
            for &k in bonds {
                let (b, o) = (&list[k as usize], &out[k as usize]);
                if b.i as usize == p {
                    *f += o.f;
                    *t += o.ti;
                } else {
                    *f -= o.f;
                    *t += o.tj;
                }
            }
        });
    }

    /// Elastic energy stored in intact bonds, J.
    pub fn energy(&self, pos: &[V3], domain: &Domain) -> f64 {
        self.list
            .iter()
            .filter(|b| !b.broken)
            .map(|b| {
                let d = domain.delta(&pos[b.i as usize], &pos[b.j as usize]).norm();
                0.5 * b.kn * (d - b.l0).powi(2) + 0.5 * b.kt * b.s.norm_squared()
            })
            .sum()
    }

    /// Appends the bonds to a checkpoint.
    pub(crate) fn encode(&self, e: &mut crate::checkpoint::Enc) {
        e.u64(self.broken);
        e.u64(self.list.len() as u64);
        for b in &self.list {
            e.u64(b.i as u64);
            e.u64(b.j as u64);
            for x in [b.l0, b.kn, b.kt, b.cn, b.ct] {
                e.f64(x);
            }
            e.v3(&b.s);
            e.flag(b.broken);
        }
    }

    /// Reads the bonds of a checkpoint for n particles.
    pub(crate) fn decode(&mut self, d: &mut crate::checkpoint::Dec, n: usize) -> Result<(), String> {
        self.broken = d.u64()?;
        let m = d.count(16 + 8 * 8 + 1)?;
        self.list.clear();
        self.of = vec![vec![]; n];
        for k in 0..m {
            let (i, j) = (d.u64()? as usize, d.u64()? as usize);
            if i >= n || j >= n {
                return Err(format!("bond {k} joins particles {i} and {j}, beyond the scene's {n}"));
            }
            let (l0, kn, kt, cn, ct) = (d.f64()?, d.f64()?, d.f64()?, d.f64()?, d.f64()?);
            let s = d.v3()?;
            let broken = d.flag()?;
            self.list.push(Bond { i: i as u32, j: j as u32, l0, kn, kt, cn, ct, s, broken });
            self.of[i].push(k as u32);
            self.of[j].push(k as u32);
        }
        Ok(())
    }
}
