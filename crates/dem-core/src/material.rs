//! Materials and their pair mixing into a [`PairTable`].
//!
//! Mixing rules for two materials a and b (overridable per pair with `[[pair]]`):
//! - Hooke stiffnesses combine as springs in series, normalised so equal materials keep their value:
//!   k = 2 k_a k_b / (k_a + k_b).
//! - Hertz: E* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b), G* = 1 / ((2 - nu_a)/G_a + (2 - nu_b)/G_b),
//!   G = E / (2 (1 + nu)) (Johnson, Contact Mechanics, 1985; Mindlin 1949).
//! - Restitution (normal and tangential), tangential damping fraction and the friction
//!   coefficients: arithmetic mean.

use crate::contact::hertz_damping_alpha;

/// Normal contact law of a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalLaw {
    /// Linear spring-dashpot, F = k_N x - C_N u_n.
    Hooke,
    /// Hertz, F = 4/3 E* sqrt(R*) x^(3/2), with Tsuji-type damping.
    Hertz,
}

/// What to do when the tangential spring exceeds the Coulomb limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overflow {
    /// Scale the spring back so |F_T| = mu_s |F_N| (the usual default; LAMMPS, LIGGGHTS).
    Truncate,
    /// Reset the spring to zero (Schwartz, Richardson & Michel 2012).
    Reset,
}

/// One material as given in the scene (SI units).
#[derive(Clone, Debug)]
pub struct Material {
    /// Name used by particle blocks and walls.
    pub name: String,
    /// Density, kg/m^3.
    pub density: f64,
    /// Normal law.
    pub normal: NormalLaw,
    /// Hooke normal stiffness k_N, N/m.
    pub stiffness: f64,
    /// Hooke tangential stiffness k_T, N/m (default 2/7 k_N).
    pub tangential_stiffness: f64,
    /// Young's modulus, Pa (Hertz).
    pub young: f64,
    /// Poisson ratio (Hertz).
    pub poisson: f64,
    /// Normal coefficient of restitution eps_N in [0, 1].
    pub restitution: f64,
    /// Tangential restitution eps_t of the hard-sphere integrator, in [-1, 1] (1: smooth, -1: perfectly rough).
    pub tangential_restitution: f64,
    /// Tangential damping C_T as a fraction of C_N.
    pub tangential_damping: f64,
    /// Static friction coefficient mu_s.
    pub friction: f64,
    /// Rolling friction coefficient mu_r (dimensionless; torque mu_r R* |F_N|).
    pub rolling_friction: f64,
    /// Twisting friction coefficient mu_t (dimensionless; torque mu_t R* |F_N|).
    pub twisting_friction: f64,
}

/// Per-pair contact parameters, precomputed once per scene.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairParams {
    /// Hooke: k_N, N/m. Hertz: 4/3 E*, Pa.
    pub k_n: f64,
    /// Hooke: k_T, N/m. Hertz: 8 G*, Pa.
    pub k_t: f64,
    /// Damping factor: C_N = damp_n sqrt(mu) (Hooke), C_N = damp_n sqrt(mu) (R* x)^(1/4) (Hertz).
    pub damp_n: f64,
    /// C_T / C_N.
    pub ct_frac: f64,
    /// Static friction mu_s.
    pub mu_s: f64,
    /// Rolling friction mu_r.
    pub mu_r: f64,
    /// Twisting friction mu_t.
    pub mu_t: f64,
    /// Requested restitution (kept for diagnostics; the hard-sphere eps_n).
    pub restitution: f64,
    /// Hard-sphere tangential restitution eps_t.
    pub eps_t: f64,
}

/// Optional per-pair overrides (`[[pair]]` in the scene).
#[derive(Clone, Debug, Default)]
pub struct PairOverride {
    /// Material indices.
    pub a: usize,
    /// Material indices.
    pub b: usize,
    /// Restitution override.
    pub restitution: Option<f64>,
    /// Tangential restitution (hard spheres).
    pub tangential_restitution: Option<f64>,
    /// Friction override.
    pub friction: Option<f64>,
    /// Rolling friction override.
    pub rolling_friction: Option<f64>,
    /// Twisting friction override.
    pub twisting_friction: Option<f64>,
}

/// Square table of [`PairParams`] indexed by two material indices, plus one row per wall.
#[derive(Clone, Debug)]
pub struct PairTable {
    n: usize,
    params: Vec<PairParams>,
    /// Particle-wall parameters, `[wall * n + material]`.
    walls: Vec<PairParams>,
}

/// Damping ratio zeta = -ln e / sqrt(pi^2 + ln^2 e) that gives restitution e for a linear spring-dashpot
/// (e = 0 gives critical damping, zeta = 1).
pub fn hooke_damping_ratio(e: f64) -> f64 {
    if e <= 0.0 {
        return 1.0;
    }
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

impl PairTable {
    /// Mixes every pair of materials, then applies the overrides.
    pub fn new(materials: &[Material], overrides: &[PairOverride]) -> Self {
        let n = materials.len();
        let mut params = vec![PairParams::default(); n * n];
        for (a, ma) in materials.iter().enumerate() {
            for (b, mb) in materials.iter().enumerate() {
                let mut e = 0.5 * (ma.restitution + mb.restitution);
                let mut eps_t = 0.5 * (ma.tangential_restitution + mb.tangential_restitution);
                let mut mu_s = 0.5 * (ma.friction + mb.friction);
                let mut mu_r = 0.5 * (ma.rolling_friction + mb.rolling_friction);
                let mut mu_t = 0.5 * (ma.twisting_friction + mb.twisting_friction);
                for o in overrides.iter().filter(|o| (o.a, o.b) == (a, b) || (o.a, o.b) == (b, a)) {
                    e = o.restitution.unwrap_or(e);
                    eps_t = o.tangential_restitution.unwrap_or(eps_t);
                    mu_s = o.friction.unwrap_or(mu_s);
                    mu_r = o.rolling_friction.unwrap_or(mu_r);
                    mu_t = o.twisting_friction.unwrap_or(mu_t);
                }
                let ct_frac = 0.5 * (ma.tangential_damping + mb.tangential_damping);
                let series = |x: f64, y: f64| {
                    if x + y > 0.0 {
                        2.0 * x * y / (x + y)
                    } else {
                        0.0
                    }
                };
                let p = match ma.normal {
                    NormalLaw::Hooke => {
                        let k_n = series(ma.stiffness, mb.stiffness);
                        PairParams {
                            k_n,
                            k_t: series(ma.tangential_stiffness, mb.tangential_stiffness),
                            damp_n: 2.0 * hooke_damping_ratio(e) * k_n.sqrt(),
                            ct_frac,
                            mu_s,
                            mu_r,
                            mu_t,
                            restitution: e,
                            eps_t,
                        }
                    }
                    NormalLaw::Hertz => {
                        let e_star = 1.0 / ((1.0 - ma.poisson.powi(2)) / ma.young + (1.0 - mb.poisson.powi(2)) / mb.young);
                        let g = |m: &Material| m.young / (2.0 * (1.0 + m.poisson));
                        let g_star = 1.0 / ((2.0 - ma.poisson) / g(ma) + (2.0 - mb.poisson) / g(mb));
                        let k_n = 4.0 / 3.0 * e_star;
                        PairParams {
                            k_n,
                            k_t: 8.0 * g_star,
                            damp_n: hertz_damping_alpha(e) * k_n.sqrt(),
                            ct_frac,
                            mu_s,
                            mu_r,
                            mu_t,
                            restitution: e,
                            eps_t,
                        }
                    }
                };
                params[a * n + b] = p;
            }
        }
        PairTable { n, params, walls: vec![] }
    }

    /// Adds the particle-wall parameters: the wall's material (or the particle's own), with the
    /// wall's restitution where it sets one (its damping recomputed for that restitution).
    pub fn with_walls(mut self, materials: &[Material], walls: &[crate::walls::Wall]) -> Self {
        let n = self.n;
        self.walls = Vec::with_capacity(walls.len() * n);
        for w in walls {
            #[allow(clippy::needless_range_loop)] // `a` is the material index, not only into `materials`
            for a in 0..n {
                let mut p = *self.get(a as u32, w.material.unwrap_or(a as u32));
                if let Some(et) = w.tangential_restitution {
                    p.eps_t = et;
                }
                if let Some(e) = w.restitution.filter(|&e| e > 0.0) {
                    p.restitution = e;
                    p.damp_n = match materials[a].normal {
                        NormalLaw::Hooke => 2.0 * hooke_damping_ratio(e) * p.k_n.sqrt(),
                        NormalLaw::Hertz => hertz_damping_alpha(e) * p.k_n.sqrt(),
                    };
                }
                self.walls.push(p);
            }
        }
        self
    }

    /// Parameters of particle material `a` against wall `w`.
    #[inline]
    pub fn wall(&self, w: usize, a: u32) -> &PairParams {
        &self.walls[w * self.n + a as usize]
    }

    /// Every entry, pairs and walls.
    pub fn all(&self) -> impl Iterator<Item = &PairParams> {
        self.params.iter().chain(self.walls.iter())
    }

    /// Parameters of the pair (a, b).
    #[inline]
    pub fn get(&self, a: u32, b: u32) -> &PairParams {
        &self.params[a as usize * self.n + b as usize]
    }

    /// The particle pairs' table as [`PairTable::get`] reads it: entry `a * n + b`, and n.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    pub(crate) fn pairs(&self) -> (&[PairParams], usize) {
        (&self.params, self.n)
    }
}
