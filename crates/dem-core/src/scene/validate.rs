//! Raw scene -> [`Scene`]: every check collects its error and validation goes on, so one run of
//! `dem-cli check` lists every problem.

use super::lists;
use super::raw::*;
use super::{ContactTime, DampingVelocity, Format, Integrator, OutputConfig, Scene, SceneError, SceneErrors, Spans};
use crate::domain::Domain;
use crate::forces::{self, ExtraConfig};
use crate::hard::HardConfig;
use crate::insert::{InsertPlan, Region};
use crate::material::{hooke_damping_ratio, Material, NormalLaw, Overflow, PairOverride, PairTable};
use crate::neighbor::build_half_list;
use crate::output::ColorBy;
use crate::rng::Rng;
use crate::state::{Particles, V3};
use crate::walls::{Geometry, Motion, Wall};

/// Steps per contact below which a fixed `dt` is refused (the largest safe dt is t_c / 10).
pub const MIN_STEPS_PER_CONTACT: f64 = 10.0;
/// Default fraction of the shortest contact duration used by `dt = "auto"`: 100 steps per contact,
/// which keeps the achieved restitution within 0.5% of the requested one for eps_N in [0.1, 1]
/// (tests/restitution_normal_impact.rs; at 50 steps the error reaches 2.5% at eps_N = 0.1).
pub const DEFAULT_DT_FRACTION: f64 = 0.01;

struct Ctx<'a> {
    spans: Spans<'a>,
    errors: Vec<SceneError>,
    /// Directory of the scene file (mesh paths are relative to it).
    dir: std::path::PathBuf,
}

impl Ctx<'_> {
    fn bad(&mut self, key: impl Into<String>, reason: impl Into<String>) {
        let key = key.into();
        let span = self.spans.find(&key, false);
        self.errors.push(SceneError::Invalid { key, reason: reason.into(), span });
    }
    fn check(&mut self, ok: bool, key: impl Into<String>, reason: impl Into<String>) -> bool {
        if !ok {
            self.bad(key, reason);
        }
        ok
    }
    fn finite3(&mut self, v: &[f64; 3], key: &str) -> V3 {
        self.check(v.iter().all(|x| x.is_finite()), key, "every component must be a finite number");
        V3::new(v[0], v[1], v[2])
    }
}

/// Turns a serde/TOML error into a [`SceneError`], recognising unknown keys.
fn from_toml_error(e: toml::de::Error, text: &str) -> SceneError {
    // serde names Rust types: say what to write instead
    let msg = e
        .message()
        .replace("expected u64", "expected a whole number >= 0")
        .replace("expected usize", "expected a whole number >= 0")
        .replace("expected u32", "expected a whole number >= 0")
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected a whole number");
    let span = e.span();
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let key = rest.split('`').next().unwrap_or("").to_string();
        let valid: Vec<String> = rest.split('`').skip(2).step_by(2).map(|s| s.to_string()).collect();
        let suggestion =
            valid.iter().map(|v| (strsim::levenshtein(v, &key), v)).filter(|(d, v)| *d <= 2.max(v.len() / 3)).min().map(|(_, v)| v.clone());
        let context = span
            .as_ref()
            .and_then(|s| text[..s.start].lines().rev().find(|l| l.trim_start().starts_with('[')))
            .map(|h| format!(" in {}", h.trim()))
            .unwrap_or_else(|| " at the top level".into());
        return SceneError::UnknownKey { key, context, span, suggestion, valid };
    }
    if msg.contains("unknown variant") || msg.contains("invalid type") || msg.contains("missing field") || msg.contains("invalid length") {
        return SceneError::Type { message: msg, span };
    }
    SceneError::Syntax { message: msg, span }
}

pub(super) fn validate(text: &str, file: &str) -> Result<Scene, SceneErrors> {
    let fail = |errors: Vec<SceneError>| SceneErrors { file: file.to_string(), source: text.to_string(), errors };
    let raw = parse_raw(text).map_err(|e| fail(vec![from_toml_error(e, text)]))?;
    let dir = std::path::Path::new(file).parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let mut c = Ctx { spans: Spans::new(text), errors: vec![], dir };
    let scene = build(&raw, &mut c, text, file);
    if c.errors.is_empty() {
        if let Some(s) = scene {
            return Ok(s);
        }
    }
    c.errors.sort_by_key(|e| e.span().map(|s| s.start).unwrap_or(usize::MAX));
    Err(fail(c.errors))
}

/// The raw scene: its plain particle lists read by [`lists::lift`], the rest by the TOML crate.
/// Where the two disagree, or the text is not valid, the TOML crate reads the whole text, so
/// its messages are those of the file.
fn parse_raw(text: &str) -> Result<RawScene, toml::de::Error> {
    if let Some(lifted) = lists::lift(text) {
        if let Ok(mut raw) = toml::from_str::<RawScene>(&lifted.text) {
            if lists::put(&mut raw.particles, lifted.lists) {
                return Ok(raw);
            }
        }
    }
    toml::from_str(text)
}

fn build(raw: &RawScene, c: &mut Ctx, text: &str, file: &str) -> Option<Scene> {
    let s = &raw.simulation;
    let integrator = match s.integrator.as_deref().unwrap_or("soft") {
        "soft" => Integrator::Soft,
        "hard" => Integrator::Hard,
        "hybrid" => Integrator::Hybrid,
        other => {
            c.bad("simulation.integrator", format!("unknown integrator \"{other}\"; valid: \"soft\" (default), \"hard\", \"hybrid\""));
            Integrator::Soft
        }
    };
    let hard = integrator == Integrator::Hard;
    c.check(s.duration.is_finite() && s.duration > 0.0, "simulation.duration", "must be a positive number of simulated seconds");
    let gravity = c.finite3(&s.gravity.unwrap_or([0.0; 3]), "simulation.gravity");
    let dt_fraction = s.dt_fraction.unwrap_or(DEFAULT_DT_FRACTION);
    c.check(
        dt_fraction > 0.0 && dt_fraction <= 1.0 / MIN_STEPS_PER_CONTACT,
        "simulation.dt-fraction",
        format!("must be in (0, {}] (at least {MIN_STEPS_PER_CONTACT} steps per contact)", 1.0 / MIN_STEPS_PER_CONTACT),
    );
    let fixed_dt = match &s.dt {
        None => None,
        Some(toml::Value::String(a)) if a == "auto" => None,
        Some(toml::Value::Float(x)) if x.is_finite() && *x > 0.0 => Some(*x),
        Some(toml::Value::Integer(x)) if *x > 0 => Some(*x as f64),
        Some(_) => {
            c.bad("simulation.dt", "must be a positive number of seconds or \"auto\"");
            None
        }
    };
    let overflow = match s.friction_overflow.as_deref().unwrap_or("truncate") {
        "truncate" => Overflow::Truncate,
        "reset" => Overflow::Reset,
        o => {
            c.bad("simulation.friction-overflow", format!("\"{o}\" is not a rule; valid: \"truncate\" (default), \"reset\""));
            Overflow::Truncate
        }
    };
    let damping_velocity = match s.damping_velocity.as_deref().unwrap_or("predicted") {
        "predicted" => DampingVelocity::Predicted,
        "half-step" => DampingVelocity::HalfStep,
        o => {
            c.bad("simulation.damping-velocity", format!("\"{o}\" is not valid; valid: \"predicted\" (default), \"half-step\""));
            DampingVelocity::Predicted
        }
    };
    if let Some(v) = s.impact_speed {
        c.check(v.is_finite() && v > 0.0, "simulation.impact-speed", "must be a positive speed in m/s (it sets the Hertz contact duration)");
    }
    // hard spheres may touch but not overlap (beyond round-off)
    let overlap_tol = s.overlap_tolerance.unwrap_or(if hard { 1e-9 } else { 0.01 });
    let separate = s.separate_overlaps.unwrap_or(false);
    if let Some(v) = s.collapse_speed {
        c.check(v.is_finite() && v >= 0.0, "simulation.collapse-speed", "must be >= 0 (m/s): impacts slower than it are elastic");
    }
    if let Some(k) = s.max_collisions_per_step {
        c.check(k > 0, "simulation.max-collisions-per-step", "must be at least 1");
    }
    let hybrid = integrator == Integrator::Hybrid;
    if !hard && s.collapse_speed.is_some() {
        c.bad("simulation.collapse-speed", "applies to `integrator = \"hard\"` only");
    }
    if let Some(v) = s.collapse_tangential_restitution {
        c.check(
            (-1.0..=1.0).contains(&v),
            "simulation.collapse-tangential-restitution",
            "must be in [-1, 1]: the eps_t of impacts the collapse rule makes elastic (1, the default: smooth; 0: the contact points stop sliding)",
        );
        if !hard {
            c.bad("simulation.collapse-tangential-restitution", "applies to `integrator = \"hard\"` only");
        }
    }
    if !hard && !hybrid && s.max_collisions_per_step.is_some() {
        c.bad("simulation.max-collisions-per-step", "applies to `integrator = \"hard\"` and `\"hybrid\"` only");
    }
    let hybrid_overlap = s.hybrid_overlap.unwrap_or(crate::hard::hybrid::DEFAULT_OVERLAP);
    if s.hybrid_overlap.is_some() {
        if !hybrid {
            c.bad("simulation.hybrid-overlap", "applies to `integrator = \"hybrid\"` only");
        }
        c.check(
            hybrid_overlap.is_finite() && hybrid_overlap > 0.0 && hybrid_overlap <= 0.2,
            "simulation.hybrid-overlap",
            "must be in (0, 0.2]: the overlap (a fraction of the smaller radius) a soft contact reaches at the speed above which approaches are hard-sphere impacts",
        );
    }
    if s.hybrid_substeps.is_some() && !hybrid {
        c.bad("simulation.hybrid-substeps", "applies to `integrator = \"hybrid\"` only");
    }
    c.check(overlap_tol >= 0.0, "simulation.overlap-tolerance", "must be >= 0 (a fraction of the smaller radius)");

    // materials
    let mut materials: Vec<Material> = Vec::new();
    for (k, m) in raw.material.iter().enumerate() {
        let key = |f: &str| format!("material[{k}].{f}");
        if m.name.is_empty() {
            c.bad(key("name"), "must not be empty");
        }
        if materials.iter().any(|o| o.name == m.name) {
            c.bad(key("name"), format!("a material named \"{}\" is already defined; names must be unique", m.name));
        }
        c.check(m.density.is_finite() && m.density > 0.0, key("density"), "must be a positive density in kg/m^3");
        let normal = match m.normal.as_deref().unwrap_or("hooke") {
            "hooke" => NormalLaw::Hooke,
            "hertz" => NormalLaw::Hertz,
            o => {
                c.bad(key("normal"), format!("\"{o}\" is not a normal law; valid: \"hooke\", \"hertz\""));
                NormalLaw::Hooke
            }
        };
        let (mut stiffness, mut kt, mut young, mut poisson) = (0.0, 0.0, 0.0, 0.0);
        match normal {
            NormalLaw::Hooke => {
                match m.stiffness {
                    Some(k) if k.is_finite() && k > 0.0 => stiffness = k,
                    Some(_) => c.bad(key("stiffness"), "must be a positive spring constant k_N in N/m"),
                    None if !hard => c.bad(key("name"), "a \"hooke\" material needs `stiffness` (k_N, N/m)"),
                    None => {}
                }
                kt = m.tangential_stiffness.unwrap_or(2.0 / 7.0 * stiffness);
                c.check(kt.is_finite() && kt >= 0.0, key("tangential-stiffness"), "must be >= 0 (N/m)");
                if m.young_modulus.is_some() || m.poisson_ratio.is_some() {
                    c.bad(key("young-modulus"), "young-modulus and poisson-ratio belong to `normal = \"hertz\"`; a hooke material uses `stiffness`");
                }
            }
            NormalLaw::Hertz => {
                match m.young_modulus {
                    Some(e) if e.is_finite() && e > 0.0 => young = e,
                    Some(_) => c.bad(key("young-modulus"), "must be a positive Young's modulus in Pa"),
                    None if !hard => c.bad(key("name"), "a \"hertz\" material needs `young-modulus` (Pa) and `poisson-ratio`"),
                    None => {}
                }
                poisson = m.poisson_ratio.unwrap_or(0.25);
                c.check(poisson > -1.0 && poisson <= 0.5, key("poisson-ratio"), "must be in (-1, 0.5]");
                if m.stiffness.is_some() || m.tangential_stiffness.is_some() {
                    c.bad(key("stiffness"), "a hertz material takes its stiffness from young-modulus and poisson-ratio; remove `stiffness`");
                }
            }
        }
        let e = m.restitution;
        let e_lo = if normal == NormalLaw::Hertz && !hard { 1e-3 } else { 0.0 };
        c.check(e.is_finite() && e >= e_lo && e <= 1.0, key("restitution"), format!("must be in [{e_lo}, 1] (1 is elastic)"));
        let nonneg = |c: &mut Ctx, v: Option<f64>, f: &str| -> f64 {
            let x = v.unwrap_or(0.0);
            c.check(x.is_finite() && x >= 0.0, key(f), "must be >= 0");
            x
        };
        let tangential_damping = nonneg(c, m.tangential_damping, "tangential-damping");
        // the hybrid's impulses stand in for soft contacts: with friction, a sticking contact's
        // tangential spring (k_T = 2/7 k_N has the normal spring's period for spheres) reverses the
        // tangential velocity, eps_t = -1, and the impulse is capped at Coulomb sliding
        let rough = hybrid && m.friction.is_some_and(|f| f > 0.0);
        let tangential_restitution = m.tangential_restitution.unwrap_or(if rough { -1.0 } else { 1.0 });
        c.check(
            (-1.0..=1.0).contains(&tangential_restitution),
            key("tangential-restitution"),
            "must be in [-1, 1] (1: smooth, 0: sticking contact points, -1: perfectly rough)",
        );
        let friction = nonneg(c, m.friction, "friction");
        let rolling_friction = nonneg(c, m.rolling_friction, "rolling-friction");
        let twisting_friction = nonneg(c, m.twisting_friction, "twisting-friction");
        materials.push(Material {
            name: m.name.clone(),
            density: m.density,
            normal,
            stiffness,
            tangential_stiffness: kt,
            young,
            poisson,
            restitution: e,
            tangential_restitution,
            tangential_damping,
            friction,
            rolling_friction,
            twisting_friction,
        });
    }
    if materials.is_empty() {
        c.bad("material", "a scene needs at least one [[material]]");
    } else if materials.iter().any(|m| m.normal != materials[0].normal) {
        c.bad("material[0].normal", "all materials of a scene must use the same normal law (hooke or hertz)");
    }
    let find_material = |c: &mut Ctx, name: &str, key: String| -> Option<u32> {
        match materials.iter().position(|m| m.name == name) {
            Some(i) => Some(i as u32),
            None => {
                let names: Vec<String> = materials.iter().map(|m| format!("\"{}\"", m.name)).collect();
                let near = materials.iter().map(|m| (strsim::levenshtein(&m.name, name), &m.name)).min().filter(|(d, _)| *d <= 2);
                let hint = near.map(|(_, n)| format!("; did you mean \"{n}\"?")).unwrap_or_default();
                c.bad(key, format!("no material named \"{name}\"; defined: {}{hint}", names.join(", ")));
                None
            }
        }
    };

    // pair overrides
    let mut overrides = Vec::new();
    for (k, p) in raw.pair.iter().enumerate() {
        let a = find_material(c, &p.materials[0], format!("pair[{k}].materials"));
        let b = find_material(c, &p.materials[1], format!("pair[{k}].materials"));
        if let Some(e) = p.restitution {
            c.check((0.0..=1.0).contains(&e), format!("pair[{k}].restitution"), "must be in [0, 1]");
        }
        if let Some(e) = p.tangential_restitution {
            c.check((-1.0..=1.0).contains(&e), format!("pair[{k}].tangential-restitution"), "must be in [-1, 1]");
        }
        for (v, f) in [(p.friction, "friction"), (p.rolling_friction, "rolling-friction"), (p.twisting_friction, "twisting-friction")] {
            if let Some(x) = v {
                c.check(x.is_finite() && x >= 0.0, format!("pair[{k}].{f}"), "must be >= 0");
            }
        }
        if let (Some(a), Some(b)) = (a, b) {
            overrides.push(PairOverride {
                a: a as usize,
                b: b as usize,
                restitution: p.restitution,
                tangential_restitution: p.tangential_restitution,
                friction: p.friction,
                rolling_friction: p.rolling_friction,
                twisting_friction: p.twisting_friction,
            });
        }
    }

    // domain
    let domain = match &raw.domain {
        None => Domain::open(),
        Some(d) => {
            let lo = c.finite3(&d.min, "domain.min");
            let hi = c.finite3(&d.max, "domain.max");
            c.check((0..3).all(|k| hi[k] > lo[k]), "domain.max", "each component must exceed the matching one of `min`");
            Domain::new(lo, hi, d.periodic.unwrap_or([false; 3]))
        }
    };

    // particles
    let seed = s.seed.unwrap_or(1);
    let mut rng = Rng::new(seed);
    let mut particles = Particles::default();
    let mut block_of: Vec<usize> = Vec::new();
    for (b, p) in raw.particles.iter().enumerate() {
        let key = |f: &str| format!("particles[{b}].{f}");
        let Some(mat) = find_material(c, &p.material, key("material")) else {
            continue;
        };
        let density = materials[mat as usize].density;
        // one radius (or a uniform range) for the block, or one per listed position
        let radius_spec = match (&p.radius, &p.radii) {
            (Some(r), None) => r.clone(),
            (None, Some(list)) => {
                if p.positions.as_ref().is_none_or(|x| x.len() != list.len()) {
                    c.bad(key("radii"), format!("has {} entries: `radii` goes with `positions`, one radius per position", list.len()));
                    continue;
                }
                if let Some(k) = list.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
                    c.bad(key(&format!("radii[{k}]")), "must be a positive radius in m");
                    continue;
                }
                let lo = list.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = list.iter().cloned().fold(0.0, f64::max);
                toml::Value::Table(toml::map::Map::from_iter([("min".to_string(), lo.into()), ("max".to_string(), hi.into())]))
            }
            (Some(_), Some(_)) => {
                c.bad(key("radii"), "give either `radius` (the block's) or `radii` (one per position), not both");
                continue;
            }
            (None, None) => {
                c.bad(key("material"), "a [[particles]] block needs `radius` (m, or { min, max }) or `radii` (one per position)");
                continue;
            }
        };
        let Some((rmin, rmax)) = radius_range(c, &radius_spec, &key("radius")) else {
            continue;
        };
        let draw_radius = |rng: &mut Rng| {
            if rmax > rmin {
                rng.range(rmin, rmax)
            } else {
                rmin
            }
        };
        let sources = [p.lattice.is_some(), p.positions.is_some(), p.random.is_some()].iter().filter(|&&x| x).count();
        if sources != 1 {
            c.bad(key("material"), "give exactly one of `lattice`, `positions` or `random` in each [[particles]] block");
            continue;
        }
        let mut pos: Vec<V3> = Vec::new();
        let mut rad: Vec<f64> = Vec::new();
        if let Some(l) = &p.lattice {
            let lo = c.finite3(&l.min, &key("lattice.min"));
            let hi = c.finite3(&l.max, &key("lattice.max"));
            let jitter = l.jitter.unwrap_or(0.0);
            let ok = c.check(l.spacing.is_finite() && l.spacing > 0.0, key("lattice.spacing"), "must be a positive distance in m")
                & c.check((0..3).all(|k| hi[k] > lo[k]), key("lattice.max"), "each component must exceed the matching one of `min`")
                & c.check((0.0..0.5).contains(&jitter), key("lattice.jitter"), "must be in [0, 0.5) (a fraction of the spacing)")
                & c.check(
                    l.spacing * (1.0 - 2.0 * jitter) >= 2.0 * rmax,
                    key("lattice.spacing"),
                    format!(
                        "spacing {} minus twice the jitter ({}) is smaller than the largest diameter {}: neighbours would overlap; use a spacing of at least {}",
                        l.spacing,
                        l.spacing * (1.0 - 2.0 * jitter),
                        2.0 * rmax,
                        2.0 * rmax / (1.0 - 2.0 * jitter)
                    ),
                );
            let inside = l.inside.as_ref().and_then(|r| region(c, r, rmax, &key("lattice.inside")));
            let ok = ok & (l.inside.is_none() || inside.is_some());
            if ok {
                let per_axis: Vec<f64> = (0..3).map(|k| ((hi[k] - lo[k]) / l.spacing + 1e-9).floor()).collect();
                let sites: f64 = per_axis.iter().product();
                let counts: Vec<usize> = per_axis.iter().map(|&x| x.min(5e7) as usize).collect();
                if c.check((1.0..=5e7).contains(&sites), key("lattice.max"), format!("gives {sites:.3e} sites; allowed 1 to 5e7")) {
                    for kz in 0..counts[2] {
                        for ky in 0..counts[1] {
                            for kx in 0..counts[0] {
                                let mut x = lo + V3::new(kx as f64 + 0.5, ky as f64 + 0.5, kz as f64 + 0.5) * l.spacing;
                                if jitter > 0.0 {
                                    for k in 0..3 {
                                        x[k] += rng.range(-jitter, jitter) * l.spacing;
                                    }
                                }
                                let r = draw_radius(&mut rng);
                                if inside.is_none_or(|g| g.contains(&x, r)) {
                                    pos.push(x);
                                    rad.push(r);
                                }
                            }
                        }
                    }
                    c.check(!pos.is_empty(), key("lattice.inside"), "no lattice site lies wholly inside this region; move it into the lattice's box");
                }
            }
        }
        if let Some(list) = &p.positions {
            for (k, x) in list.iter().enumerate() {
                pos.push(c.finite3(x, &key(&format!("positions[{k}]"))));
                rad.push(match &p.radii {
                    Some(r) => r[k],
                    None => draw_radius(&mut rng),
                });
            }
        }
        if let Some(r) = &p.random {
            let region = region(c, &r.region, rmax, &key("random.region"));
            let ok = c.check(r.count > 0 && r.count <= 50_000_000, key("random.count"), "must be 1 to 5e7");
            if let (Some(region), true) = (region, ok) {
                let radii: Vec<f64> = (0..r.count).map(|_| draw_radius(&mut rng)).collect();
                match place_random(&mut rng, &region, &radii, &particles.pos, &particles.radius) {
                    Ok(v) => {
                        pos.extend(v);
                        rad.extend(radii);
                    }
                    Err(usize::MAX) => c.bad(
                        key("random.region"),
                        "the region spans more than 1e8 particle diameters cubed; random placement needs a region closer to the particles' size",
                    ),
                    Err(placed) => c.bad(
                        key("random.count"),
                        format!(
                            "only {placed} of {} particles fit without overlap in the region (random sequential addition, 2000 tries each); enlarge the region or lower the count",
                            r.count
                        ),
                    ),
                }
            }
        }
        let n = pos.len();
        let vels = match &p.velocities {
            Some(v) if v.len() != n => {
                c.bad(key("velocities"), format!("has {} entries but the block has {n} particles", v.len()));
                vec![V3::zeros(); n]
            }
            Some(v) => v.iter().enumerate().map(|(k, x)| c.finite3(x, &key(&format!("velocities[{k}]")))).collect(),
            None => vec![c.finite3(&p.velocity.unwrap_or([0.0; 3]), &key("velocity")); n],
        };
        if p.velocities.is_some() && p.velocity.is_some() {
            c.bad(key("velocity"), "give either `velocity` (one for all) or `velocities` (one per particle), not both");
        }
        let mut vels = vels;
        if let Some(rv) = &p.random_velocity {
            if p.velocities.is_some() {
                c.bad(
                    key("random-velocity"),
                    "give either `velocities` (one per particle) or `random-velocity`, not both (`velocity` may add a mean drift)",
                );
            } else if c.check(rv.speed.is_finite() && rv.speed >= 0.0, key("random-velocity.speed"), "must be an RMS speed >= 0 in m/s") {
                // isotropic Maxwellian: three normal components of variance speed^2 / 3
                let sigma = rv.speed / 3f64.sqrt();
                for v in vels.iter_mut() {
                    *v += V3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * sigma;
                }
            }
        }
        let omegas = match &p.angular_velocities {
            Some(v) if v.len() != n => {
                c.bad(key("angular-velocities"), format!("has {} entries but the block has {n} particles", v.len()));
                vec![V3::zeros(); n]
            }
            Some(v) => v.iter().enumerate().map(|(k, x)| c.finite3(x, &key(&format!("angular-velocities[{k}]")))).collect(),
            None => vec![V3::zeros(); n],
        };
        for k in 0..n {
            let id = particles.len() as u64;
            let mut x = pos[k];
            domain.wrap(&mut x);
            particles.push(id, x, vels[k], omegas[k], rad[k], density, mat);
            block_of.push(b);
        }
    }
    if particles.is_empty() && raw.insert.is_empty() && c.errors.is_empty() {
        c.bad("particles", "the scene has no particles: add a [[particles]] or an [[insert]] block");
    }

    // walls
    let mut walls = Vec::new();
    for (w, raw_wall) in raw.wall.iter().enumerate() {
        let key = |f: &str| format!("wall[{w}].{f}");
        let Some(geometry) = wall_geometry(c, raw_wall, w) else {
            continue;
        };
        let origin = c.finite3(&raw_wall.origin.unwrap_or([0.0; 3]), &key("origin"));
        let orient = c.finite3(&raw_wall.orient.unwrap_or([0.0, 0.0, 1.0]), &key("orient"));
        if !c.check(orient.norm() > 0.0, key("orient"), "must be a non-zero vector (it is normalised)") {
            continue;
        }
        if raw_wall.angular_speed.is_some_and(|s| s != 0.0) && !geometry.axisymmetric() {
            c.bad(
                key("angular-speed"),
                format!("a `{}` wall is not symmetric about its axis and cannot spin; use translation or oscillation", raw_wall.kind),
            );
        }
        let material = match &raw_wall.material {
            Some(m) => find_material(c, m, key("material")),
            None => None,
        };
        let color = raw_wall.color.unwrap_or([0.6, 0.6, 0.6]);
        c.check(color.iter().all(|x| (0.0..=1.0).contains(x)), key("color"), "each component must be in [0, 1]");
        let transparency = raw_wall.transparency.unwrap_or(0.0);
        c.check((0.0..=1.0).contains(&transparency), key("transparency"), "must be in [0, 1]");
        let motion = Motion {
            velocity: c.finite3(&raw_wall.velocity.unwrap_or([0.0; 3]), &key("velocity")),
            amplitude: raw_wall.oscillation_amplitude.unwrap_or(0.0),
            frequency: raw_wall.oscillation_frequency.unwrap_or(0.0),
            angular_speed: raw_wall.angular_speed.unwrap_or(0.0),
        };
        c.check(motion.amplitude.is_finite() && motion.amplitude >= 0.0, key("oscillation-amplitude"), "must be >= 0 (m)");
        c.check(motion.frequency.is_finite() && motion.frequency >= 0.0, key("oscillation-frequency"), "must be >= 0 (Hz)");
        c.check(motion.angular_speed.is_finite(), key("angular-speed"), "must be finite (rad/s)");
        if let Some(e) = raw_wall.restitution {
            c.check(
                e.is_finite() && e <= 1.0,
                key("restitution"),
                "must be <= 1: (0, 1] a contact, 0 sticks particles to the wall, < 0 removes them",
            );
        }
        if let Some(e) = raw_wall.tangential_restitution {
            c.check((-1.0..=1.0).contains(&e), key("tangential-restitution"), "must be in [-1, 1] (1: smooth)");
        }
        walls.push(Wall {
            restitution: raw_wall.restitution,
            tangential_restitution: raw_wall.tangential_restitution,
            name: raw_wall.name.clone().unwrap_or_else(|| format!("wall[{w}]")),
            geometry,
            origin,
            orient: orient.normalize(),
            motion,
            material,
            color,
            transparency,
        });
    }

    // output
    let interval = raw.output.as_ref().and_then(|o| o.interval).unwrap_or(if s.duration > 0.0 { s.duration / 100.0 } else { 1.0 });
    c.check(interval.is_finite() && interval > 0.0, "output.interval", "must be a positive number of simulated seconds");
    let checkpoint_interval = raw.output.as_ref().and_then(|o| o.checkpoint_interval);
    if let Some(v) = checkpoint_interval {
        c.check(
            v.is_finite() && v > 0.0,
            "output.checkpoint-interval",
            "must be a positive number of simulated seconds (leave it out for a checkpoint every 2 minutes of run time)",
        );
    }
    let mut formats = Vec::new();
    for (k, f) in raw.output.as_ref().and_then(|o| o.formats.clone()).unwrap_or_else(|| vec!["hdf5".into()]).iter().enumerate() {
        match f.as_str() {
            "hdf5" | "h5md" => formats.push(Format::Hdf5),
            "mcap" => formats.push(Format::Mcap),
            other => c.bad(format!("output.formats[{k}]"), format!("\"{other}\" is not an output format; valid: \"hdf5\", \"mcap\"")),
        }
    }
    let color_by = match raw.output.as_ref().and_then(|o| o.color_by.as_deref()).unwrap_or("material") {
        "material" => ColorBy::Material,
        "speed" => ColorBy::Speed,
        "height" => ColorBy::Height,
        other => {
            c.bad("output.color-by", format!("\"{other}\" is not a colouring; valid: \"material\" (default), \"speed\", \"height\""));
            ColorBy::Material
        }
    };
    if !c.errors.is_empty() {
        return None;
    }

    // particles glued to a wall from the start (a drum's roughness)
    let mut glued = Vec::new();
    for (b, p) in raw.particles.iter().enumerate() {
        let Some(name) = &p.glued_to else { continue };
        let Some(w) = walls.iter().position(|w| &w.name == name) else {
            let names: Vec<String> = walls.iter().map(|w| format!("`{}`", w.name)).collect();
            let valid = if names.is_empty() { "the scene has no walls".to_string() } else { format!("walls: {}", names.join(", ")) };
            c.bad(format!("particles[{b}].glued-to"), format!("names no wall (`{name}`); give a wall's `name` ({valid})"));
            continue;
        };
        glued.extend((0..particles.len()).filter(|&i| block_of[i] == b).map(|i| (i, w)));
    }

    // initial overlaps
    if separate && !particles.is_empty() {
        if let Err(msg) = separate_overlaps(&mut particles, &domain, if hard { &walls } else { &[] }) {
            c.bad("simulation.separate-overlaps", msg);
        }
    }
    if hard && !particles.is_empty() {
        let mut bad = Vec::new();
        for (k, wall) in walls.iter().enumerate() {
            for i in 0..particles.len() {
                let r = particles.radius[i];
                if let Some(sp) = wall.closest(&particles.pos[i], 0.0, r * (1.0 - overlap_tol)) {
                    bad.push((i, k, r - sp.dist));
                }
            }
        }
        if let Some(&(i, k, x)) = bad.first() {
            c.bad(
                format!("particles[{}]", block_of[i]),
                format!(
                    "{} particle(s) overlap a wall at the start, first particle {i} (block {}) and wall `{}` by {x:.3e} m; hard spheres may touch but not overlap: move them, or set `simulation.separate-overlaps = true`",
                    bad.len(),
                    block_of[i],
                    walls[k].name
                ),
            );
        }
    }
    if !particles.is_empty() {
        let (start, nbr) = build_half_list(&particles.pos, &particles.radius, &domain, 0.0, None);
        let mut bad = Vec::new();
        for i in 0..particles.len() {
            for &j in &nbr[start[i] as usize..start[i + 1] as usize] {
                let j = j as usize;
                let d = domain.delta(&particles.pos[i], &particles.pos[j]).norm();
                let x = particles.radius[i] + particles.radius[j] - d;
                if x > overlap_tol * particles.radius[i].min(particles.radius[j]) {
                    bad.push((i, j, x));
                }
            }
        }
        if let Some(&(i, j, x)) = bad.first() {
            c.bad(
                format!("particles[{}]", block_of[i]),
                format!(
                    "{} pair(s) of particles overlap at the start beyond the tolerance ({} of the smaller radius), first particles {i} and {j} (of blocks {} and {}) by {x:.3e} m; move them apart, raise `simulation.overlap-tolerance`, or set `simulation.separate-overlaps = true`",
                    bad.len(),
                    overlap_tol,
                    block_of[i],
                    block_of[j]
                ),
            );
        }
        let cut = 2.0 * (2.0 * particles.max_radius() + s.skin.unwrap_or(0.4 * particles.max_radius()));
        for k in 0..3 {
            if domain.periodic[k] && domain.period(k) < cut {
                c.bad(
                    "domain.max",
                    format!("the periodic length along {} must be at least {cut:.3e} m (twice the largest diameter plus skin)", ["x", "y", "z"][k]),
                );
            }
        }
    }

    let inserts = insert_blocks(raw, c, &materials, &mut particles, &mut rng, s.duration);

    let extra = extra_config(raw, c, hard, &domain);

    // contact duration and dt
    let table = PairTable::new(&materials, &overrides);
    let mut contact_time = if hard {
        ContactTime { t_c: f64::INFINITY, pair: "none (hard spheres)".into() }
    } else {
        shortest_contact(&materials, &table, &particles, &walls, gravity, s.impact_speed, hybrid.then_some(hybrid_overlap))
    };
    if let (Some(b), false) = (&extra.bonds, particles.is_empty()) {
        // a bond between the smallest, lightest particles oscillates fastest: pi / omega is its
        // half period, the "contact duration" of a bond
        let r_min = particles.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let m_min = particles.mass.iter().cloned().fold(f64::INFINITY, f64::min);
        let t_b = std::f64::consts::PI / b.max_rate2(r_min, m_min).sqrt();
        if t_b < contact_time.t_c {
            contact_time = ContactTime { t_c: t_b, pair: "a bond (half period)".into() };
        }
    }
    // self-gravity: the automatic step also resolves the fastest orbit, a grazing one about the
    // densest material (period 2 pi sqrt(3 / (4 pi G rho)) ~ 3 / sqrt(G rho)): 0.01 / sqrt(G rho)
    // gives it about 300 steps. A fixed dt is the user's choice.
    let gravity_dt = match &extra.gravity {
        Some(g) => 0.01 / (g.g * materials.iter().map(|m| m.density).fold(0.0, f64::max)).sqrt(),
        None => f64::INFINITY,
    };
    let safe = contact_time.t_c / MIN_STEPS_PER_CONTACT;
    let dt = match fixed_dt {
        _ if hard => fixed_dt.unwrap_or_else(|| hard_auto_dt(&particles, &walls, gravity, s.duration).min(gravity_dt)),
        Some(dt) => {
            c.check(
                dt <= safe,
                "simulation.dt",
                format!(
                    "dt = {dt:.3e} s cannot resolve the shortest contact ({} lasts {:.3e} s): the largest safe value is {safe:.3e} s (t_c / {MIN_STEPS_PER_CONTACT}); or use dt = \"auto\" ({:.3e} s)",
                    contact_time.pair,
                    contact_time.t_c,
                    contact_time.t_c * dt_fraction
                ),
            );
            dt
        }
        None => (contact_time.t_c * dt_fraction).min(gravity_dt),
    };
    if dt.is_finite() && dt > 0.0 && s.duration / dt > 1e13 {
        c.bad(
            "simulation.duration",
            format!("{:.3e} steps of {dt:.3e} s: more than 1e13 steps cannot finish; shorten the duration or raise dt", s.duration / dt),
        );
    }
    if s.duration / interval > 1e7 {
        c.bad(
            "output.interval",
            format!("{:.3e} frames: more than 1e7 frames is no trajectory anyone can store; raise the interval", s.duration / interval),
        );
    }
    if !dt.is_finite() {
        c.bad("simulation.dt", "no contact can happen in this scene, so \"auto\" has no contact duration to follow; give dt in seconds");
    }
    let skin = s.skin.unwrap_or(if hard { 1.0 } else { 0.4 } * particles.max_radius());
    c.check(skin.is_finite() && skin >= 0.0, "simulation.skin", "must be >= 0 (m)");
    if !c.errors.is_empty() {
        return None;
    }
    let used: Vec<bool> = (0..materials.len()).map(|m| particles.material.contains(&(m as u32))).collect();
    let mut uses = (false, false, false);
    for a in 0..materials.len() {
        for b in 0..materials.len() {
            let wall_b = walls.iter().any(|w| w.material == Some(b as u32)) || a == b;
            if used[a] && (used[b] || wall_b) {
                let p = table.get(a as u32, b as u32);
                uses.0 |= p.mu_s > 0.0;
                uses.1 |= p.mu_r > 0.0;
                uses.2 |= p.mu_t > 0.0;
            }
        }
    }
    let n_particles = particles.len();
    Some(Scene {
        file: file.to_string(),
        source: text.to_string(),
        dt,
        dt_auto: fixed_dt.is_none(),
        dt_fraction,
        contact_time,
        duration: s.duration,
        gravity,
        seed,
        inserts,
        skin,
        skin_auto: s.skin.is_none(),
        sort_every: s.sort_every.unwrap_or(1000),
        overflow,
        damping_velocity,
        domain,
        output: OutputConfig { interval, formats, color_by, checkpoint_interval },
        materials,
        overrides,
        particles,
        glued,
        walls,
        integrator,
        hybrid_overlap,
        hybrid_substeps: s.hybrid_substeps.unwrap_or(false),
        hard: HardConfig {
            // the hybrid's impacts are all faster than their thresholds: no collapse rule
            collapse_speed: if hybrid { 0.0 } else { s.collapse_speed.unwrap_or(gravity.norm() * dt) },
            collapse_eps_t: s.collapse_tangential_restitution.unwrap_or(1.0),
            max_collisions_per_step: s.max_collisions_per_step.unwrap_or(1000 + 100 * n_particles as u64),
        },
        uses_friction: uses.0,
        uses_rolling: uses.1,
        uses_twisting: uses.2,
        extra,
    })
}

/// The `[self-gravity]`, `[bonds]` and `[cohesion]` tables.
fn extra_config(raw: &RawScene, c: &mut Ctx, hard: bool, domain: &Domain) -> ExtraConfig {
    use forces::bonds::{BondConfig, Formation};
    use forces::cohesion::CohesionConfig;
    use forces::self_gravity::{GravityConfig, Method};
    let mut out = ExtraConfig::default();
    let positive = |c: &mut Ctx, v: f64, key: &str, what: &str| c.check(v.is_finite() && v > 0.0, key, format!("must be a positive {what}"));
    if let Some(g) = &raw.self_gravity {
        let cfg = GravityConfig {
            g: g.g.unwrap_or(6.674e-11),
            theta: g.theta.unwrap_or(0.5),
            softening: g.softening.unwrap_or(0.0),
            method: match g.method.as_deref().unwrap_or("tree") {
                "tree" => Method::Tree,
                "direct" => Method::Direct,
                m => {
                    c.bad("self-gravity.method", format!("\"{m}\" is not a method; valid: \"tree\" (Barnes-Hut, default), \"direct\" (every pair)"));
                    Method::Tree
                }
            },
        };
        positive(c, cfg.g, "self-gravity.G", "gravitational constant (m^3 kg^-1 s^-2; default 6.674e-11)");
        c.check(
            cfg.theta > 0.0 && cfg.theta <= 1.0,
            "self-gravity.theta",
            "the opening angle must be in (0, 1] (0.5 is usual; smaller is more accurate)",
        );
        c.check(cfg.softening.is_finite() && cfg.softening >= 0.0, "self-gravity.softening", "must be a length >= 0 (m)");
        if domain.periodic.iter().any(|&p| p) {
            c.bad(
                "self-gravity",
                "self-gravity needs an open domain: periodic images (Ewald sums) are not implemented; set `domain.periodic = [false, false, false]`",
            );
        }
        out.gravity = Some(cfg);
    }
    if let Some(b) = &raw.bonds {
        let cfg = BondConfig {
            form: match b.form.as_deref().unwrap_or("start") {
                "start" => Formation::Start,
                "contact" => Formation::Contact,
                f => {
                    c.bad(
                        "bonds.form",
                        format!(
                            "\"{f}\" is not valid; valid: \"start\" (pairs near at the start, default), \"contact\" (also pairs that meet later)"
                        ),
                    );
                    Formation::Start
                }
            },
            capture: b.capture_distance.unwrap_or(0.0),
            young: b.young_modulus,
            poisson: b.poisson_ratio.unwrap_or(0.25),
            radius_ratio: b.radius_ratio.unwrap_or(1.0),
            damping_ratio: b.damping_ratio.unwrap_or(0.0),
            max_strain: b.max_strain,
        };
        c.check(cfg.capture.is_finite() && cfg.capture >= 0.0, "bonds.capture-distance", "must be a surface gap >= 0 (m)");
        positive(c, cfg.young, "bonds.young-modulus", "Young's modulus (Pa)");
        c.check(cfg.poisson > -1.0 && cfg.poisson < 0.5, "bonds.poisson-ratio", "must be in (-1, 0.5)");
        positive(c, cfg.radius_ratio, "bonds.radius-ratio", "ratio (bond radius / smaller particle radius)");
        c.check(
            cfg.damping_ratio.is_finite() && cfg.damping_ratio >= 0.0,
            "bonds.damping-ratio",
            "must be >= 0 (0: elastic bonds, 1: critical damping)",
        );
        positive(c, cfg.max_strain, "bonds.max-strain", "tensile strain (e.g. 0.01)");
        if hard {
            c.bad("bonds", "bonds need soft-sphere contacts: use `simulation.integrator = \"soft\"`");
        }
        out.bonds = Some(cfg);
    }
    if let Some(k) = &raw.cohesion {
        let mut cfg = CohesionConfig::default();
        match (k.hamaker, k.min_gap) {
            (Some(a), Some(s_min)) => {
                positive(c, a, "cohesion.hamaker", "Hamaker constant (J), e.g. 4.3e-20 for lunar regolith");
                positive(c, s_min, "cohesion.min-gap", "cut-off distance (m), e.g. 4e-10");
                let range = k.range.unwrap_or(1000.0 * s_min);
                c.check(range.is_finite() && range > s_min, "cohesion.range", "must be a gap (m) larger than `min-gap`");
                cfg.vdw = Some((a, s_min, range));
            }
            (None, None) => {
                if k.range.is_some() {
                    c.bad("cohesion.range", "`range` belongs to van der Waals cohesion: give `hamaker` and `min-gap` too");
                }
            }
            (Some(_), None) => c.bad("cohesion.hamaker", "van der Waals cohesion needs `min-gap` (the cut-off distance, m) as well"),
            (None, Some(_)) => c.bad("cohesion.min-gap", "van der Waals cohesion needs `hamaker` (the Hamaker constant, J) as well"),
        }
        if let Some(e) = k.energy_density {
            positive(c, e, "cohesion.energy-density", "cohesion energy density (J/m^3) of the simplified JKR model");
            cfg.sjkr = Some(e);
        }
        if cfg.vdw.is_none() && cfg.sjkr.is_none() {
            c.bad("cohesion", "give `hamaker` and `min-gap` (van der Waals), or `energy-density` (simplified JKR), or both");
        }
        if hard {
            c.bad("cohesion", "cohesion needs soft-sphere contacts: use `simulation.integrator = \"soft\"`");
        }
        out.cohesion = Some(cfg);
    }
    out
}

/// Wall types and the geometric keys each takes (beyond the common ones).
const WALL_TYPES: [(&str, &[&str]); 8] = [
    ("mesh", &["file", "scale"]),
    ("plane", &[]),
    ("triangle", &["vertex1", "vertex2"]),
    ("rectangle", &["vertex1", "vertex2"]),
    ("disk", &["radius", "hole-radius"]),
    ("cylinder-infinite", &["radius"]),
    ("cylinder-finite", &["radius", "length", "taper"]),
    ("shell", &["radius", "open-angle"]),
];

/// The geometry of wall `w`, checking that it has the keys its type needs and no others.
fn wall_geometry(c: &mut Ctx, r: &RawWall, w: usize) -> Option<Geometry> {
    let key = |f: &str| format!("wall[{w}].{f}");
    let Some((_, keys)) = WALL_TYPES.iter().find(|(t, _)| *t == r.kind) else {
        let names: Vec<String> = WALL_TYPES.iter().map(|(t, _)| format!("\"{t}\"")).collect();
        // close in spelling, or sharing the first four letters (e.g. "cylindre")
        let prefix: String = r.kind.chars().take(4).collect();
        let near: Vec<String> = WALL_TYPES
            .iter()
            .filter(|(t, _)| strsim::levenshtein(t, &r.kind) <= 3 || (prefix.len() == 4 && t.starts_with(&prefix)))
            .map(|(t, _)| format!("\"{t}\""))
            .collect();
        let hint = if near.is_empty() { String::new() } else { format!("; did you mean {}?", near.join(" or ")) };
        c.bad(key("type"), format!("\"{}\" is not a wall type; valid: {}{hint}", r.kind, names.join(", ")));
        return None;
    };
    let present = [
        ("radius", r.radius.is_some()),
        ("hole-radius", r.hole_radius.is_some()),
        ("length", r.length.is_some()),
        ("taper", r.taper.is_some()),
        ("open-angle", r.open_angle.is_some()),
        ("vertex1", r.vertex1.is_some()),
        ("vertex2", r.vertex2.is_some()),
        ("file", r.file.is_some()),
        ("scale", r.scale.is_some()),
    ];
    let mut ok = true;
    for (k, there) in present {
        if there && !keys.contains(&k) {
            let valid = if keys.is_empty() { "none".to_string() } else { keys.join(", ") };
            c.bad(key(k), format!("`{k}` does not apply to a \"{}\" wall (its geometric keys: {valid})", r.kind));
            ok = false;
        }
    }
    let mut length = |c: &mut Ctx, v: Option<f64>, k: &str, required: bool| -> f64 {
        match v {
            Some(x) if x.is_finite() && x >= 0.0 => x,
            Some(_) => {
                c.bad(key(k), "must be a length >= 0 in m (0 gives the degenerate form)");
                ok = false;
                0.0
            }
            None if required => {
                c.bad(key("type"), format!("a \"{}\" wall needs `{k}`", r.kind));
                ok = false;
                0.0
            }
            None => 0.0,
        }
    };
    let g = match r.kind.as_str() {
        "plane" => Geometry::Plane,
        "triangle" | "rectangle" => {
            let (Some(a), Some(b)) = (r.vertex1, r.vertex2) else {
                c.bad(key("type"), format!("a \"{}\" wall needs `vertex1` and `vertex2` (vectors from the origin)", r.kind));
                return None;
            };
            let (v1, v2) = (c.finite3(&a, &key("vertex1")), c.finite3(&b, &key("vertex2")));
            if r.kind == "triangle" {
                Geometry::Triangle { v1, v2 }
            } else {
                Geometry::Rectangle { v1, v2 }
            }
        }
        "disk" => {
            let radius = length(c, r.radius, "radius", true);
            let hole = length(c, r.hole_radius, "hole-radius", false);
            if hole > radius {
                c.bad(key("hole-radius"), format!("the hole ({hole}) is larger than the disk ({radius})"));
                ok = false;
            }
            Geometry::Disk { radius, hole }
        }
        "cylinder-infinite" => Geometry::CylinderInfinite { radius: length(c, r.radius, "radius", true) },
        "cylinder-finite" => {
            let radius = length(c, r.radius, "radius", true);
            let length_ = length(c, r.length, "length", true);
            let taper = r.taper.unwrap_or(0.0);
            if !(0.0..=1.0).contains(&taper) {
                c.bad(key("taper"), "must be in [0, 1] (0: cylinder, 1: cone to a point at -length/2)");
                ok = false;
            }
            Geometry::CylinderFinite { radius, length: length_, taper }
        }
        "shell" => {
            let radius = length(c, r.radius, "radius", true);
            let open = r.open_angle.unwrap_or(0.0);
            if !(0.0..=360.0).contains(&open) {
                c.bad(key("open-angle"), "must be in [0, 360] degrees (0: whole sphere, 180: hemisphere)");
                ok = false;
            }
            Geometry::Shell { radius, open: open.to_radians() }
        }
        "mesh" => {
            let Some(f) = &r.file else {
                c.bad(key("type"), "a \"mesh\" wall needs `file` (an .stl or .obj path, relative to the scene file)");
                return None;
            };
            let scale = r.scale.unwrap_or(1.0);
            if !(scale.is_finite() && scale > 0.0) {
                c.bad(key("scale"), "must be a positive factor");
                return None;
            }
            let path = std::path::Path::new(&c.dir).join(f);
            match crate::walls::mesh::load(&path, scale) {
                Ok(m) => Geometry::Mesh(std::sync::Arc::new(m)),
                Err(e) => {
                    c.bad(key("file"), e);
                    return None;
                }
            }
        }
        _ => return None,
    };
    ok.then_some(g)
}

/// `radius = 0.5e-3` or `radius = { min = ..., max = ..., distribution = "uniform" }`.
fn radius_range(c: &mut Ctx, v: &toml::Value, key: &str) -> Option<(f64, f64)> {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(x) => Some(*x as f64),
        _ => None,
    };
    let (lo, hi) = match v {
        toml::Value::Table(t) => {
            for k in t.keys() {
                if !["min", "max", "distribution"].contains(&k.as_str()) {
                    let span = c.spans.find(&format!("{key}.{k}"), true);
                    c.errors.push(SceneError::UnknownKey {
                        key: k.clone(),
                        context: format!(" in `{key}`"),
                        span,
                        suggestion: None,
                        valid: vec!["min".into(), "max".into(), "distribution".into()],
                    });
                }
            }
            match t.get("distribution").map(|d| d.as_str()) {
                None | Some(Some("uniform")) => {}
                _ => c.bad(format!("{key}.distribution"), "valid: \"uniform\""),
            }
            (t.get("min").and_then(num), t.get("max").and_then(num))
        }
        other => (num(other), num(other)),
    };
    match (lo, hi) {
        (Some(a), Some(b)) if a.is_finite() && a > 0.0 && b >= a && b.is_finite() => Some((a, b)),
        _ => {
            c.bad(key, "must be a positive radius in m, or { min = ..., max = ... } with 0 < min <= max");
            None
        }
    }
}

/// Random sequential addition of spheres with the given radii into a box (or the sphere `ball`
/// inside it), on a hash grid, around
/// the particles already placed (`old_pos`, `old_rad`: earlier blocks).
/// `Err(placed)` when 2000 attempts per particle were not enough, `Err(usize::MAX)` for a box
/// of more than 1e8 cells.
fn place_random(rng: &mut Rng, region: &Region, radii: &[f64], old_pos: &[V3], old_rad: &[f64]) -> Result<Vec<V3>, usize> {
    let rmax = radii.iter().chain(old_rad).cloned().fold(0.0, f64::max);
    let (lo, hi) = region.bounds(0.0);
    let h = 2.0 * rmax;
    let cells: f64 = (0..3).map(|k| ((hi[k] - lo[k]) / h).floor().max(1.0)).product();
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN fails the test too
    if !(cells <= 1e8) {
        return Err(usize::MAX); // more than 1e8 particle-sized cells: too large to fill this way
    }
    let dims: Vec<usize> = (0..3).map(|k| (((hi[k] - lo[k]) / h).floor() as usize).max(1)).collect();
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let cell = |x: &V3| -> [usize; 3] {
        let mut c = [0; 3];
        for k in 0..3 {
            c[k] = (((x[k] - lo[k]) / h).floor().max(0.0) as usize).min(dims[k] - 1);
        }
        c
    };
    // earlier particles that reach into the box take part as obstacles, indexed after the new ones
    let near_box = |x: &V3, r: f64| (0..3).all(|k| x[k] + r > lo[k] && x[k] - r < hi[k]);
    let obstacles: Vec<(V3, f64)> = old_pos.iter().zip(old_rad).filter(|(x, &r)| near_box(x, r)).map(|(x, &r)| (*x, r)).collect();
    let base = radii.len();
    for (k, (x, _)) in obstacles.iter().enumerate() {
        let cc = cell(x);
        grid[(cc[2] * dims[1] + cc[1]) * dims[0] + cc[0]].push((base + k) as u32);
    }
    let at = |j: usize, out: &[V3]| {
        if j < base {
            (out[j], radii[j])
        } else {
            obstacles[j - base]
        }
    };
    let mut out: Vec<V3> = Vec::with_capacity(radii.len());
    for (i, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..2000 {
            let Some(x) = region.sample(rng, r) else { continue };
            let cc = cell(&x);
            let mut free = true;
            'search: for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let q = [cc[0] as i64 + dx, cc[1] as i64 + dy, cc[2] as i64 + dz];
                        if (0..3).any(|k| q[k] < 0 || q[k] >= dims[k] as i64) {
                            continue;
                        }
                        let f = (q[2] as usize * dims[1] + q[1] as usize) * dims[0] + q[0] as usize;
                        for &j in &grid[f] {
                            let (y, rj) = at(j as usize, &out);
                            let rr = r + rj;
                            if (x - y).norm_squared() < rr * rr {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                let f = (cc[2] * dims[1] + cc[1]) * dims[0] + cc[0];
                grid[f].push(i as u32);
                out.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(i);
        }
    }
    Ok(out)
}

/// A region (`box = { min, max }` or `sphere = { center, radius }`) that holds particles up to
/// radius `rmax`; `key` names it in errors.
fn region(c: &mut Ctx, r: &RawRegion, rmax: f64, key: &str) -> Option<Region> {
    match (&r.box_, &r.sphere, &r.cylinder) {
        (Some(b), None, None) => {
            let lo = c.finite3(&b.min, &format!("{key}.box.min"));
            let hi = c.finite3(&b.max, &format!("{key}.box.max"));
            c.check(
                (0..3).all(|k| hi[k] - lo[k] > 2.0 * rmax),
                format!("{key}.box.max"),
                "the box must be wider than the largest diameter along every axis",
            )
            .then_some(Region::Box { lo, hi })
        }
        (None, Some(sp), None) => {
            let centre = c.finite3(&sp.center, &format!("{key}.sphere.center"));
            c.check(
                sp.radius.is_finite() && sp.radius > rmax,
                format!("{key}.sphere.radius"),
                "must be a radius (m) larger than the largest particle radius",
            )
            .then_some(Region::Sphere { centre, radius: sp.radius })
        }
        (None, None, Some(cy)) => {
            let k = |f: &str| format!("{key}.cylinder.{f}");
            let origin = c.finite3(&cy.origin, &k("origin"));
            let orient = c.finite3(&cy.orient.unwrap_or([0.0, 0.0, 1.0]), &k("orient"));
            let taper = cy.taper.unwrap_or(0.0);
            let narrow = cy.radius * (1.0 - taper);
            let ok = c.check(orient.norm() > 0.0, k("orient"), "must be a nonzero axis direction")
                & c.check((0.0..1.0).contains(&taper), k("taper"), "must be in [0, 1): the radius at -length/2 is (1 - taper) radius")
                & c.check(
                    cy.radius.is_finite() && narrow > rmax,
                    k("radius"),
                    "must be a radius (m) whose narrow end, (1 - taper) radius, exceeds the largest particle radius",
                )
                & c.check(cy.length.is_finite() && cy.length > 2.0 * rmax, k("length"), "must be a length (m) above the largest diameter");
            let hole = cy.hole_radius.unwrap_or(0.0);
            let ok = ok
                && c.check(
                    hole.is_finite() && hole >= 0.0 && (cy.radius - hole) * (1.0 - taper) > 2.0 * rmax,
                    k("hole-radius"),
                    "must be a radius (m) >= 0 that leaves a shell thicker than the largest diameter at both ends: (radius - hole-radius) (1 - taper) > 2 r_max",
                );
            ok.then(|| Region::Cylinder { origin, axis: orient.normalize(), radius: cy.radius, length: cy.length, taper, hole })
        }
        _ => {
            c.bad(key, "give the region as `box = { min, max }`, `sphere = { center, radius }` or `cylinder = { origin, orient, radius, length, taper, hole-radius }` (one of them)");
            None
        }
    }
}

/// `[[insert]]` blocks: each appends its dormant slots (radii drawn now, from the scene's
/// generator; flagged removed until inserted) to `particles`.
fn insert_blocks(raw: &RawScene, c: &mut Ctx, materials: &[Material], particles: &mut Particles, rng: &mut Rng, duration: f64) -> Vec<InsertPlan> {
    let mut plans = Vec::new();
    for (b, ins) in raw.insert.iter().enumerate() {
        let key = |f: &str| format!("insert[{b}].{f}");
        let mat = materials.iter().position(|m| m.name == ins.material);
        if mat.is_none() {
            let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
            c.bad(key("material"), format!("no material named \"{}\"; defined: {}", ins.material, names.join(", ")));
        }
        let radii = radius_range(c, &ins.radius, &key("radius"));
        let (rmin, rmax) = radii.unwrap_or((0.0, 0.0));
        let ok = c.check(ins.rate.is_finite() && ins.rate > 0.0, key("rate"), "must be a positive number of particles per second")
            & c.check(ins.count > 0 && ins.count <= 50_000_000, key("count"), "must be 1 to 5e7 particles");
        let start = ins.start.unwrap_or(0.0);
        let every = ins.every.unwrap_or((duration / 100.0).min(0.01));
        let ok = ok
            & c.check(start.is_finite() && start >= 0.0, key("start"), "must be a time >= 0 in s")
            & c.check(every.is_finite() && every > 0.0, key("every"), "must be a positive time between batches in s");
        let velocity = c.finite3(&ins.velocity.unwrap_or([0.0; 3]), &key("velocity"));
        let region = region(c, &ins.region, rmax, &key("region"));
        let (Some(region), Some(mat), Some(_), true) = (region, mat, radii, ok) else { continue };
        let first = particles.len();
        let density = materials[mat].density;
        let parked = region.centre();
        for _ in 0..ins.count {
            let r = if rmax > rmin { rng.range(rmin, rmax) } else { rmin };
            particles.push(particles.len() as u64, parked, velocity, V3::zeros(), r, density, mat as u32);
            let i = particles.len() - 1;
            particles.removed[i] = true;
        }
        plans.push(InsertPlan { first, count: ins.count, region, rate: ins.rate, start, every, velocity });
    }
    plans
}

/// Shortest contact duration among the pairs that can occur (particle-particle for every pair of
/// materials present, particle-wall for each wall's material), using each material's smallest
/// particles. Hooke: t_c = pi / (omega_0 sqrt(1 - zeta^2)), omega_0 = sqrt(k_N / mu) (pi / omega_0
/// when critically damped). Hertz: the elastic t_c = 2.868 (mu^2 / (R* E*^2 v))^(1/5) at a reference
/// impact speed v: `simulation.impact-speed` if given, else the largest of the initial speeds (wall
/// speeds included), sqrt(2 |g| H) over the particles' height range H, and 0.1 m/s. Under the
/// hybrid rule (`hybrid` = its threshold overlap) no soft contact is faster than the pair's
/// threshold speed, so v is at most that.
fn shortest_contact(
    materials: &[Material],
    table: &PairTable,
    p: &Particles,
    walls: &[Wall],
    gravity: V3,
    impact_speed: Option<f64>,
    hybrid: Option<f64>,
) -> ContactTime {
    let nm = materials.len();
    let mut smallest: Vec<Option<(f64, f64)>> = vec![None; nm]; // (mass, radius) of the smallest particle
    for i in 0..p.len() {
        let m = p.material[i] as usize;
        if smallest[m].is_none_or(|(mm, _)| p.mass[i] < mm) {
            smallest[m] = Some((p.mass[i], p.radius[i]));
        }
    }
    let v_ref = impact_speed.unwrap_or_else(|| {
        let vmax = p.vel.iter().map(|v| v.norm()).fold(0.0, f64::max) + walls.iter().map(|w| w.max_normal_speed()).fold(0.0, f64::max);
        vmax.max(fall_speed(p, gravity)).max(0.1)
    });
    let mut best = ContactTime { t_c: f64::INFINITY, pair: String::new() };
    let mut consider = |a: usize, b: usize, mu: f64, r_eff: f64, r_min: f64, label: String| {
        let pp = table.get(a as u32, b as u32);
        let t = match materials[a].normal {
            NormalLaw::Hooke => {
                let w0 = (pp.k_n / mu).sqrt();
                let z = hooke_damping_ratio(pp.restitution);
                if z < 1.0 {
                    std::f64::consts::PI / (w0 * (1.0 - z * z).sqrt())
                } else {
                    std::f64::consts::PI / w0
                }
            }
            NormalLaw::Hertz => {
                let e_star = 0.75 * pp.k_n;
                let v = match hybrid {
                    Some(overlap) => {
                        let rule = crate::hard::hybrid::Hybrid { law: NormalLaw::Hertz, overlap, floor: 0.0, substep: false };
                        v_ref.min(rule.threshold2(pp, mu, r_eff, r_min).sqrt())
                    }
                    None => v_ref,
                };
                2.868 * (mu * mu / (r_eff * e_star * e_star * v)).powf(0.2)
            }
        };
        if t < best.t_c {
            best = ContactTime { t_c: t, pair: label };
        }
    };
    for a in 0..nm {
        let Some((ma, ra)) = smallest[a] else {
            continue;
        };
        for b in a..nm {
            if let Some((mb, rb)) = smallest[b] {
                consider(a, b, ma * mb / (ma + mb), ra * rb / (ra + rb), ra.min(rb), format!("{}-{}", materials[a].name, materials[b].name));
            }
        }
        for w in walls {
            let b = w.material.map(|m| m as usize).unwrap_or(a);
            consider(a, b, ma, ra, ra, format!("{}-{}", materials[a].name, w.name));
        }
    }
    best
}

/// Hard-sphere `dt = "auto"`: the time for the fastest expected particle to cross a tenth of the
/// smallest radius. The speed scale is the largest initial speed (walls' included) or the fall
/// speed sqrt(2 |g| H) over the particles' height range, whichever is larger; with neither, a
/// thousandth of the duration. Collisions are exact for any dt: it sets the neighbour-list
/// cadence and the cost of each step's prediction, not the accuracy.
fn hard_auto_dt(p: &Particles, walls: &[Wall], gravity: V3, duration: f64) -> f64 {
    let r_min = p.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    let v_wall = walls.iter().map(|w| w.max_normal_speed()).fold(0.0, f64::max);
    let v_max = p.vel.iter().map(|v| v.norm()).fold(0.0, f64::max).max(v_wall);
    let v = v_max.max(fall_speed(p, gravity));
    if v > 0.0 && r_min.is_finite() {
        (0.1 * r_min / v).min(duration)
    } else {
        duration / 1000.0
    }
}

/// Pushes overlapping particles apart (and, for hard spheres, out of walls), half the overlap
/// each per pass, until none remains; in index order, so the result is deterministic.
fn separate_overlaps(p: &mut Particles, domain: &Domain, walls: &[Wall]) -> Result<(), String> {
    const PASSES: usize = 1000;
    for _ in 0..PASSES {
        let mut moved = false;
        let (start, nbr) = build_half_list(&p.pos, &p.radius, domain, 0.0, None);
        for i in 0..p.len() {
            for &j in &nbr[start[i] as usize..start[i + 1] as usize] {
                let j = j as usize;
                let d = domain.delta(&p.pos[i], &p.pos[j]);
                let dist = d.norm();
                let sigma = p.radius[i] + p.radius[j];
                if dist < sigma {
                    let n = if dist > 0.0 { d / dist } else { V3::new(0.0, 0.0, 1.0) };
                    let push = n * (0.5 * (sigma - dist) * (1.0 + 1e-6));
                    p.pos[i] += push;
                    p.pos[j] -= push;
                    moved = true;
                }
            }
            for w in walls {
                let r = p.radius[i];
                if let Some(sp) = w.closest(&p.pos[i], 0.0, r) {
                    p.pos[i] = sp.point + sp.normal * (r * (1.0 + 1e-9));
                    moved = true;
                }
            }
        }
        for x in p.pos.iter_mut() {
            domain.wrap(x);
        }
        if !moved {
            return Ok(());
        }
    }
    Err(format!("overlaps remain after {PASSES} separation passes: the particles do not fit; lower their number or enlarge the region"))
}

/// sqrt(2 |g| H): the speed of a fall over the particles' height range H along gravity (plus a
/// diameter); 0 without gravity.
fn fall_speed(p: &Particles, gravity: V3) -> f64 {
    let g = gravity.norm();
    if g == 0.0 {
        return 0.0;
    }
    let gd = gravity / g;
    let (lo, hi) = p.pos.iter().map(|x| x.dot(&gd)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
    (2.0 * g * ((hi - lo).max(0.0) + 2.0 * p.max_radius())).sqrt()
}
