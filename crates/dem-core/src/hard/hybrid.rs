//! The hybrid rule (`integrator = "hybrid"`): which approaches are hard-sphere impacts.
//!
//! A hybrid step is the soft-sphere leapfrog (half kick, drift, forces, half kick) whose drift is
//! event-driven: every pair (or particle and wall) apart at the start of its prediction whose
//! normal approach speed u exceeds the pair's threshold u_h when it touches takes the hard-sphere
//! eps_n / eps_t impulse at that instant instead of entering a spring contact. Slower approaches
//! and lasting contacts (pairs already overlapping, however fast they move) are soft-sphere
//! contacts: a pulse travels through a resting bed as a soft-sphere pulse, not as an instant chain
//! of impulses. So the dense, slow part of a scene is integrated exactly as by
//! `integrator = "soft"` (bit for bit while nothing is fast), and fast impacts from outside never
//! compress a spring beyond the threshold overlap, whatever their speed.
//!
//! The threshold is the speed at which an undamped soft contact between the two would overlap by
//! `overlap` (default [`DEFAULT_OVERLAP`]) of the smaller radius, so it follows from the materials
//! and sizes alone:
//! - Hooke: mu u^2 / 2 = k_N x^2 / 2, so u_h = x sqrt(k_N / mu);
//! - Hertz: mu u^2 / 2 = (2/5) k sqrt(R*) x^(5/2) with k = 4/3 E*, so u_h^2 = 4/5 k sqrt(R*) x^(5/2) / mu;
//!
//! with x = overlap x min(r_i, r_j), mu the reduced mass (the particle's mass against a wall or a
//! particle stuck to one). Soft contacts then never see an approach faster than u_h, so the
//! automatic dt of a Hertz scene is set at u_h, not at the fastest impact.
//!
//! # Sub-steps (`hybrid-substeps = true`)
//!
//! An impulse is the right model of a binary impact only: a grain struck while in contact with
//! others is pushed back by them during the impact, which an impulse ignores (a projectile into a
//! resting bed keeps an error of about 30% in the kinetic energy that no dt removes). With
//! sub-steps, each step first finds the region of fast approaches that are not binary
//! (`Simulation::fast_region`): a pair whose relative speed u exceeds u_h / 2 is fast, and it is
//! an impact only if neither member has a third body (particle or wall) within the overlap the
//! impact reaches, x_h (u / u_h) for Hooke and x_h (u / u_h)^(4/5) for Hertz, or if that
//! overlap would pass a quarter of the smaller radius (springs too soft for the impact: an
//! impulse is then the better model); otherwise both members join the region, as does the other
//! member of any fast pair with one member in it.
//! The region takes no impulses: its grains take m leapfrog sub-steps of dt / m with the soft
//! contact forces of their pairs and walls (springs advanced by the sub-step), their partners
//! outside standing on their own straight paths through the step; m = ceil((v / u_min)^(1/5))
//! for Hertz contacts (the contact duration goes as v^(-1/5); v the region's fastest relative
//! speed, u_min the scene's lowest threshold) and 1 for Hooke contacts (whose duration does not
//! depend on the speed). The rest of the scene keeps dt, set at the threshold speed, and its
//! binary fast impacts stay impulses. So the region is integrated as soft spheres would
//! integrate it, at its own dt, and the result converges to the soft-sphere one; a pair across
//! the region's edge takes the sub-steps' impulses on one side and the step's end-point kicks on
//! the other, so momentum is kept to second order in dt rather than to round-off. Off by default:
//! a fast impact into a bed then compresses its springs as far as a soft contact would (up to a
//! quarter radius), so a scene whose springs were chosen soft for the hybrid's impulses (the
//! model atmosphere's 25 N/m) changes its model, though its scale heights stay within 5%
//! (tests/python/test_model_atmosphere.py).

use crate::material::{NormalLaw, PairParams, PairTable};
use crate::state::Particles;

/// The default threshold overlap, as a fraction of the smaller radius: 2% (the automatic dt
/// keeps soft contacts near 1% at the scene's reference speed).
pub const DEFAULT_OVERLAP: f64 = 0.02;

/// The hybrid rule of a scene.
#[derive(Clone, Copy, Debug)]
pub struct Hybrid {
    /// The scene's normal law.
    pub law: NormalLaw,
    /// Threshold overlap, as a fraction of the smaller radius.
    pub overlap: f64,
    /// A lower bound of every pair's and wall's threshold speed, m/s: a particle slower than this
    /// less the fastest speed of the step can have no impact, so its predictions are skipped.
    pub floor: f64,
    /// Sub-step the region of fast approaches onto grains in lasting contact (`hybrid-substeps`).
    pub substep: bool,
}

impl Hybrid {
    /// The rule for a scene, its floor from the smallest radius, the largest mass and the softest
    /// pair or wall (each threshold grows with the radius and the stiffness, and falls with the
    /// reduced mass, which is at most the largest mass).
    pub fn new(law: NormalLaw, overlap: f64, substep: bool, table: &PairTable, p: &Particles) -> Self {
        let r_min = p.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let m_max = p.mass.iter().cloned().fold(0.0, f64::max);
        let k_min = table.all().map(|pp| pp.k_n).fold(f64::INFINITY, f64::min);
        let mut h = Hybrid { law, overlap, floor: 0.0, substep };
        if r_min.is_finite() && m_max > 0.0 && k_min.is_finite() {
            let pp = PairParams { k_n: k_min, ..Default::default() };
            h.floor = h.threshold2(&pp, m_max, 0.5 * r_min, r_min).sqrt();
        }
        h
    }

    /// The squared threshold speed u_h^2 of a pair, m^2/s^2: `mu` reduced mass, `r_star` effective
    /// radius, `r_min` the smaller radius.
    #[inline]
    pub fn threshold2(&self, pp: &PairParams, mu: f64, r_star: f64, r_min: f64) -> f64 {
        let x = self.overlap * r_min;
        match self.law {
            NormalLaw::Hooke => x * x * pp.k_n / mu,
            NormalLaw::Hertz => 0.8 * pp.k_n * r_star.sqrt() * x * x * x.sqrt() / mu,
        }
    }

    /// The deepest overlap, m, of a soft contact closing at `u` whose squared threshold speed is
    /// `u2` (at least the threshold overlap x_h = `overlap` x `r_min`): the undamped contact's
    /// energy balance scaled from the threshold, x_h (u / u_h) for Hooke, x_h (u / u_h)^(4/5)
    /// for Hertz.
    #[inline]
    pub fn impact_overlap(&self, u: f64, u2: f64, r_min: f64) -> f64 {
        let ratio = (u * u / u2).max(1.0);
        self.overlap
            * r_min
            * match self.law {
                NormalLaw::Hooke => ratio.sqrt(),
                NormalLaw::Hertz => ratio.powf(0.4),
            }
    }
}
