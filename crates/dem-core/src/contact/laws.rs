//! The contact laws of `docs/physics.md`, one trait per axis.

use crate::material::{Overflow, PairParams};
use crate::state::V3;

/// Geometry and kinematics of one contact, as seen from particle p.
#[derive(Clone, Copy, Debug)]
pub struct Geom {
    /// Unit normal from n (or the wall) to p.
    pub n: V3,
    /// Overlap x = s_p + s_n - |r_p - r_n| (> 0 in contact), m.
    pub overlap: f64,
    /// Relative velocity of the contact points, u = (v_p + l_p n x w_p) - (v_n - l_n n x w_n), m/s.
    pub u: V3,
    /// Relative angular velocity w_p - w_n, rad/s.
    pub w_rel: V3,
    /// Reduced radius R* = s_p s_n / (s_p + s_n) (s_p against a wall), m.
    pub r_eff: f64,
    /// Reduced mass mu = m_p m_n / (m_p + m_n) (m_p against a wall), kg.
    pub mu: f64,
    /// Time step, s.
    pub dt: f64,
}

/// What a normal law gives for one contact.
#[derive(Clone, Copy, Debug)]
pub struct NormalOut {
    /// Total normal force along n on p (spring + dashpot; not clipped), N.
    pub f: f64,
    /// Damping coefficient C_N of this contact, kg/s.
    pub c_n: f64,
    /// Tangential stiffness k_T of this contact, N/m.
    pub k_t: f64,
    /// Tangent normal stiffness dF/dx of the spring, N/m (sets the rolling and twisting springs).
    pub k_n: f64,
}

/// A normal force law.
pub trait Normal: Copy + Send + Sync + 'static {
    /// The linear law, which the batched pair pass ([`super::batch`]) computes.
    const HOOKE: bool = false;
    /// Hertz's law, which the batched pair pass computes too.
    const HERTZ: bool = false;
    /// Normal force for overlap `x` and normal relative speed `vn` (negative while approaching).
    fn force(&self, x: f64, vn: f64, r_eff: f64, mu: f64, p: &PairParams) -> NormalOut;
    /// Elastic energy stored at overlap `x`, J.
    fn energy(&self, x: f64, r_eff: f64, p: &PairParams) -> f64;
    /// Dissipation potential D(x) with dD/dx = C_N(x), so the dashpot's impulse over a step in which
    /// the overlap moves from x0 to x1 is D(x1) - D(x0).
    fn dissipation(&self, x: f64, r_eff: f64, mu: f64, p: &PairParams) -> f64;

    /// The force averaged over a step in which the contact begins or ends: the overlap moves
    /// linearly from `x0` (t - dt/2) to `x1` (t + dt/2) and is negative at one end. The spring gives
    /// (U(x1) - U(x0)) / (x1 - x0) and the dashpot (D(x1) - D(x0)) / dt, both of the clipped overlap,
    /// i.e. exactly the impulse of the part of the step spent in contact. Without this, the dashpot
    /// acts over the whole step of first and last contact, an O(dt) error in the restitution.
    #[inline]
    fn window(&self, x0: f64, x1: f64, dt: f64, r_eff: f64, mu: f64, p: &PairParams) -> NormalOut {
        let (a, b) = (x0.max(0.0), x1.max(0.0));
        let f_el = (self.energy(b, r_eff, p) - self.energy(a, r_eff, p)) / (x1 - x0);
        let f_d = (self.dissipation(b, r_eff, mu, p) - self.dissipation(a, r_eff, mu, p)) / dt;
        let mid = 0.5 * a.max(b);
        let at = self.force(mid, 0.0, r_eff, mu, p);
        NormalOut { f: f_el + f_d, ..at }
    }
}

/// Linear spring-dashpot: F = k_N x - C_N u_n with C_N = 2 zeta sqrt(k_N mu),
/// zeta = -ln e / sqrt(pi^2 + ln^2 e): restitution e exactly while the force is not clipped.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hooke;

impl Normal for Hooke {
    const HOOKE: bool = true;
    #[inline(always)]
    fn force(&self, x: f64, vn: f64, _r_eff: f64, mu: f64, p: &PairParams) -> NormalOut {
        let c_n = p.damp_n * mu.sqrt();
        NormalOut { f: p.k_n * x - c_n * vn, c_n, k_t: p.k_t, k_n: p.k_n }
    }
    #[inline]
    fn energy(&self, x: f64, _r_eff: f64, p: &PairParams) -> f64 {
        0.5 * p.k_n * x * x
    }
    #[inline]
    fn dissipation(&self, x: f64, _r_eff: f64, mu: f64, p: &PairParams) -> f64 {
        p.damp_n * mu.sqrt() * x
    }
}

/// Hertz: F = 4/3 E* sqrt(R* x) x, Mindlin tangential stiffness k_T = 8 G* sqrt(R* x), and Tsuji-type
/// damping C_N = alpha sqrt(mu k_h) x^(1/4) with k_h = 4/3 E* sqrt(R*) (Tsuji, Tanaka & Ishida 1992).
/// That damping gives a restitution independent of impact speed; instead of Tsuji's polynomial fit,
/// alpha is found by solving the dimensionless contact equation ([`hertz_damping_alpha`]), so the
/// requested restitution is met to the solver's accuracy (about 1e-8).
#[derive(Clone, Copy, Debug, Default)]
pub struct Hertz;

impl Normal for Hertz {
    const HERTZ: bool = true;
    #[inline(always)]
    fn force(&self, x: f64, vn: f64, r_eff: f64, mu: f64, p: &PairParams) -> NormalOut {
        let a = (r_eff * x).sqrt();
        let c_n = p.damp_n * (mu * a).sqrt();
        NormalOut { f: p.k_n * a * x - c_n * vn, c_n, k_t: p.k_t * a, k_n: 1.5 * p.k_n * a }
    }
    #[inline]
    fn energy(&self, x: f64, r_eff: f64, p: &PairParams) -> f64 {
        0.4 * p.k_n * (r_eff * x).sqrt() * x * x
    }
    #[inline]
    fn dissipation(&self, x: f64, r_eff: f64, mu: f64, p: &PairParams) -> f64 {
        // C_N = damp sqrt(mu) (R* x)^(1/4): D = damp sqrt(mu) R*^(1/4) (4/5) x^(5/4)
        0.8 * p.damp_n * mu.sqrt() * (r_eff * x).sqrt().sqrt() * x
    }
}

/// Restitution of the dimensionless Hertz-Tsuji contact X'' = -X^(3/2) - alpha X^(1/4) X', X(0) = 0,
/// X'(0) = 1, ending when X returns to 0 (RK4, step 1e-4 of the dimensionless time x0/v; about 3e4 steps).
pub fn hertz_restitution(alpha: f64) -> f64 {
    let h = 1.0e-4;
    let acc = |x: f64, v: f64| {
        let xp = x.max(0.0);
        -xp * xp.sqrt() - alpha * xp.sqrt().sqrt() * v
    };
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..100_000_000u64 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            // the crossing lies inside this step: interpolate the velocity linearly in x
            let f = x / (x - xn);
            return -(v + f * (vn - v));
        }
        x = xn;
        v = vn;
    }
    0.0
}

/// The Tsuji-type damping constant alpha for which the Hertz contact has restitution `e` (bisection on
/// [`hertz_restitution`], which decreases monotonically with alpha). `e` is clamped to [1e-3, 1].
pub fn hertz_damping_alpha(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let e = e.max(1e-3);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while hertz_restitution(hi) > e {
        hi *= 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if hertz_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A disabled axis: no history, no force.
#[derive(Clone, Copy, Debug, Default)]
pub struct Off;

/// A tangential force law.
pub trait Tangential: Copy + Send + Sync + 'static {
    /// Per-contact history (`()` when stateless).
    type History: Default + Copy + Send + Sync + std::fmt::Debug + Flat;
    /// Tangential force on p for tangential relative velocity `u_t`.
    fn force(&self, g: &Geom, u_t: V3, nf: &NormalOut, h: &mut Self::History, p: &PairParams) -> V3;
    /// Elastic energy in the spring, J.
    fn energy(&self, h: &Self::History, nf: &NormalOut) -> f64;
    /// The spring of [`TangentialSpring`] and its overflow rule (truncate?), as the batched
    /// pair pass computes it; `None` for no tangential force.
    fn batch_rule(&self) -> Option<bool>;
    /// The history as the spring's three numbers (zero without a spring).
    fn spring(h: &Self::History) -> [f64; 3];
    /// Sets the history from the spring's three numbers.
    fn set_spring(h: &mut Self::History, s: [f64; 3]);
}

impl Tangential for Off {
    type History = ();
    #[inline(always)]
    fn force(&self, _: &Geom, _: V3, _: &NormalOut, _: &mut (), _: &PairParams) -> V3 {
        V3::zeros()
    }
    fn energy(&self, _: &(), _: &NormalOut) -> f64 {
        0.0
    }
    fn batch_rule(&self) -> Option<bool> {
        None
    }
    fn spring(_: &()) -> [f64; 3] {
        [0.0; 3]
    }
    fn set_spring(_: &mut (), _: [f64; 3]) {}
}

/// Tangential spring S with history, kept in the current tangent plane (projected and rescaled to its
/// length each step), stretched by u_T dt; F_T = -k_T S - C_T u_T, bounded by mu_s max(F_N, 0).
#[derive(Clone, Copy, Debug)]
pub struct TangentialSpring {
    /// What to do with S when |F_T| exceeds the Coulomb limit.
    pub overflow: Overflow,
}

/// Rotates a history vector into the plane normal to `n`, keeping its length.
#[inline(always)]
fn into_plane(s: V3, n: V3) -> V3 {
    let len2 = s.norm_squared();
    if len2 == 0.0 {
        return s;
    }
    let sp = s - n * s.dot(&n);
    let lp2 = sp.norm_squared();
    if lp2 > 0.0 {
        sp * (len2 / lp2).sqrt()
    } else {
        V3::zeros()
    }
}

impl Tangential for TangentialSpring {
    type History = V3;
    #[inline(always)]
    fn force(&self, g: &Geom, u_t: V3, nf: &NormalOut, s: &mut V3, p: &PairParams) -> V3 {
        *s = into_plane(*s, g.n) + u_t * g.dt;
        let c_t = p.ct_frac * nf.c_n;
        let mut f = -*s * nf.k_t - u_t * c_t;
        // Coulomb needs compression: the brief pull of the unclipped dashpot at the end of a
        // contact carries no friction.
        let fc = p.mu_s * nf.f.max(0.0);
        let f2 = f.norm_squared();
        if f2 > fc * fc {
            f *= fc / f2.sqrt();
            *s = match self.overflow {
                Overflow::Truncate if nf.k_t > 0.0 => (f + u_t * c_t) * (-1.0 / nf.k_t),
                _ => V3::zeros(),
            };
        }
        f
    }
    fn energy(&self, s: &V3, nf: &NormalOut) -> f64 {
        0.5 * nf.k_t * s.norm_squared()
    }
    fn batch_rule(&self) -> Option<bool> {
        Some(self.overflow == Overflow::Truncate)
    }
    #[inline(always)]
    fn spring(s: &V3) -> [f64; 3] {
        [s.x, s.y, s.z]
    }
    #[inline(always)]
    fn set_spring(s: &mut V3, v: [f64; 3]) {
        *s = V3::new(v[0], v[1], v[2]);
    }
}

/// A rolling-resistance law: torque on p.
pub trait Rolling: Copy + Send + Sync + 'static {
    /// The spring of [`RollingSpring`], which the batched pair pass computes.
    const SPRING: bool = false;
    /// The history as the spring's three numbers (zero without a spring).
    fn spring(_: &Self::History) -> [f64; 3] {
        [0.0; 3]
    }
    /// Sets the history from the spring's three numbers.
    fn set_spring(_: &mut Self::History, _: [f64; 3]) {}
    /// Per-contact history.
    type History: Default + Copy + Send + Sync + std::fmt::Debug + Flat;
    /// Rolling torque on p (minus it acts on n).
    fn torque(&self, g: &Geom, nf: &NormalOut, h: &mut Self::History, p: &PairParams) -> V3;
    /// Elastic energy, J.
    fn energy(&self, h: &Self::History, g: &Geom, nf: &NormalOut, p: &PairParams) -> f64;
}

impl Rolling for Off {
    type History = ();
    #[inline(always)]
    fn torque(&self, _: &Geom, _: &NormalOut, _: &mut (), _: &PairParams) -> V3 {
        V3::zeros()
    }
    fn energy(&self, _: &(), _: &Geom, _: &NormalOut, _: &PairParams) -> f64 {
        0.0
    }
}

/// Elastic-plastic spring-dashpot rolling resistance without the dashpot (Ai, Chen, Rotter & Ooi 2011,
/// "type C" without viscous part): theta accumulates the part of w_p - w_n perpendicular to n,
/// M = -k_r theta with k_r = 2.25 mu_r^2 R*^2 k_N, limited to mu_r R* |F_N| (mu_r dimensionless; the
/// slide's mu_r carries a length, here R* supplies it). The spring removes the chatter of a
/// sign-switching torque at zero rolling speed.
#[derive(Clone, Copy, Debug, Default)]
pub struct RollingSpring;

impl Rolling for RollingSpring {
    type History = V3;
    const SPRING: bool = true;
    #[inline(always)]
    fn spring(s: &V3) -> [f64; 3] {
        [s.x, s.y, s.z]
    }
    #[inline(always)]
    fn set_spring(s: &mut V3, v: [f64; 3]) {
        *s = V3::new(v[0], v[1], v[2]);
    }
    #[inline(always)]
    fn torque(&self, g: &Geom, nf: &NormalOut, th: &mut V3, p: &PairParams) -> V3 {
        let w_perp = g.w_rel - g.n * g.w_rel.dot(&g.n);
        *th = into_plane(*th, g.n) + w_perp * g.dt;
        let k_r = 2.25 * p.mu_r * p.mu_r * g.r_eff * g.r_eff * nf.k_n;
        let mut m = -*th * k_r;
        let mc = p.mu_r * g.r_eff * nf.f.max(0.0);
        let m2 = m.norm_squared();
        if m2 > mc * mc {
            m *= mc / m2.sqrt();
            *th = if k_r > 0.0 { m * (-1.0 / k_r) } else { V3::zeros() };
        }
        m
    }
    fn energy(&self, th: &V3, g: &Geom, nf: &NormalOut, p: &PairParams) -> f64 {
        0.5 * 2.25 * p.mu_r * p.mu_r * g.r_eff * g.r_eff * nf.k_n * th.norm_squared()
    }
}

/// A twisting-resistance law: torque on p about n.
pub trait Twisting: Copy + Send + Sync + 'static {
    /// No twisting resistance ([`Off`]).
    const OFF: bool = false;
    /// Per-contact history.
    type History: Default + Copy + Send + Sync + std::fmt::Debug + Flat;
    /// Twisting torque on p (minus it acts on n).
    fn torque(&self, g: &Geom, nf: &NormalOut, h: &mut Self::History, p: &PairParams) -> V3;
    /// Elastic energy, J.
    fn energy(&self, h: &Self::History, g: &Geom, nf: &NormalOut, p: &PairParams) -> f64;
}

impl Twisting for Off {
    const OFF: bool = true;
    type History = ();
    #[inline(always)]
    fn torque(&self, _: &Geom, _: &NormalOut, _: &mut (), _: &PairParams) -> V3 {
        V3::zeros()
    }
    fn energy(&self, _: &(), _: &Geom, _: &NormalOut, _: &PairParams) -> f64 {
        0.0
    }
}

/// Twisting resistance as a limited spring on the relative twist angle about n: M = -k_tw phi n with
/// k_tw = 2.25 mu_t^2 R*^2 k_N (the rolling spring's form), limited to mu_t R* |F_N|.
#[derive(Clone, Copy, Debug, Default)]
pub struct TwistingSpring;

impl Twisting for TwistingSpring {
    type History = f64;
    #[inline(always)]
    fn torque(&self, g: &Geom, nf: &NormalOut, phi: &mut f64, p: &PairParams) -> V3 {
        *phi += g.w_rel.dot(&g.n) * g.dt;
        let k = 2.25 * p.mu_t * p.mu_t * g.r_eff * g.r_eff * nf.k_n;
        let mut m = -k * *phi;
        let mc = p.mu_t * g.r_eff * nf.f.max(0.0);
        if m.abs() > mc {
            m = mc.copysign(m);
            *phi = if k > 0.0 { -m / k } else { 0.0 };
        }
        g.n * m
    }
    fn energy(&self, phi: &f64, g: &Geom, nf: &NormalOut, p: &PairParams) -> f64 {
        0.5 * 2.25 * p.mu_t * p.mu_t * g.r_eff * g.r_eff * nf.k_n * phi * phi
    }
}

/// Contact history as plain numbers, for checkpoints.
pub trait Flat: Sized {
    /// Numbers per value.
    const LEN: usize;
    /// Appends the value's numbers.
    fn put(&self, out: &mut Vec<f64>);
    /// Reads a value back from `LEN` numbers.
    fn get(src: &[f64]) -> Self;
    /// The value seen from the other particle of the pair (p and n swapped, as when particles
    /// are renumbered): the tangential and rolling springs (vectors built from u and
    /// w_p - w_n, which change sign with n) change sign; the twist angle ((w_p - w_n) . n) does not.
    fn swapped(self) -> Self;
}

impl Flat for () {
    const LEN: usize = 0;
    fn put(&self, _: &mut Vec<f64>) {}
    fn get(_: &[f64]) -> Self {}
    fn swapped(self) -> Self {}
}

impl Flat for f64 {
    const LEN: usize = 1;
    fn put(&self, out: &mut Vec<f64>) {
        out.push(*self);
    }
    fn get(src: &[f64]) -> Self {
        src[0]
    }
    fn swapped(self) -> Self {
        self
    }
}

impl Flat for V3 {
    const LEN: usize = 3;
    fn put(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(self.as_slice());
    }
    fn get(src: &[f64]) -> Self {
        V3::new(src[0], src[1], src[2])
    }
    fn swapped(self) -> Self {
        -self
    }
}
