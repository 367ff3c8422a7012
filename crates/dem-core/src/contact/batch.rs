//! The pair pass of the commonest law sets (Hooke or Hertz normal force, a tangential spring or
//! none, a rolling spring or none, no twisting resistance, no hybrid rule) in batches the
//! compiler vectorises.
//!
//! The scalar pass evaluates each pair's contact in a chain of dependent square roots, divisions
//! and branches; one contact runs little faster than its latency allows. Here a block's pairs
//! within reach (of the two particles' reach radii: radius and speed, `reach_radii` in
//! kernel.rs) are first gathered, one lane each, into arrays of `LANES` numbers per quantity
//! (the pairs out of reach are settled on the way, as in the scalar pass); then one straight
//! loop without branches computes every lane's contact (both the whole-step and the window
//! force, chosen by a select), which the compiler turns into vector code (four or eight lanes
//! under AVX2 or AVX-512, detected at run time); then the results are scattered into the block
//! sums in entry order. Every operation is the scalar pass's, in its order, and IEEE arithmetic
//! rounds each one alike in a vector lane and in a scalar register, so the results are
//! bit-identical to the scalar pass's (tests/batched_pairs.rs checks it).
//!
//! Where the machine has AVX-512 (F and VL), the gather itself runs eight entries at a time
//! ([`gather8`]: the partners' positions and radii by hardware gathers, the reach test in one
//! compare, the entries within reach written by compress stores) and so does the fetch of the
//! kept lanes' other inputs ([`fetch8`]); both compute exactly what the entry-by-entry code
//! does. On the settle scene's dense segment this made the pair pass 13-18% faster. Where the
//! machine has AVX2 but not AVX-512 ([`gather4`], [`fetch4`]), four entries at a time, the
//! particles' vectors read by row loads and transposes instead of hardware gathers (slower than
//! the scalar code on AMD's Zen 3), the kept lanes moved to the front by permutation tables.

#[cfg(target_arch = "x86_64")]
use crate::material::PairParams;
use crate::state::V3;

/// Lanes per batch: 64 pairs of 33 numbers fill about 17 KiB, within L1.
pub(super) const LANES: usize = 64;

// the contact arithmetic runs eight lanes at a time ([`lanes`])
const _: () = assert!(LANES.is_multiple_of(8));

/// A particle's position and reach radius ([`super::kernel`]'s `reach_radii`) in one aligned
/// record of 32 bytes, `[x, y, z, reach]`: the gather's reach test reads one record (one load,
/// within one cache line) per particle instead of a position and a radius from two arrays.
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Reach(pub [f64; 4]);

impl Reach {
    /// The reach radius, m.
    pub fn radius(&self) -> f64 {
        self.0[3]
    }

    /// The position, m: the particle's, bit for bit.
    #[inline(always)]
    pub fn position(&self) -> V3 {
        V3::new(self.0[0], self.0[1], self.0[2])
    }
}

/// Inputs and results of one batch, a quantity per array.
pub(super) struct Batch {
    /// Lanes filled.
    pub len: usize,
    /// Entry (within the block), particle i, particle j of each lane.
    pub kk: [u32; LANES],
    pub i: [u32; LANES],
    pub j: [u32; LANES],
    /// r_i - r_j (image-corrected) and its square.
    pub d: [[f64; LANES]; 3],
    pub r2: [f64; LANES],
    /// Radii and masses.
    pub ri: [f64; LANES],
    pub rj: [f64; LANES],
    pub mi: [f64; LANES],
    pub mj: [f64; LANES],
    /// v_i - v_j, w_i, w_j (the dashpot velocities).
    pub dv: [[f64; LANES]; 3],
    pub wi: [[f64; LANES]; 3],
    pub wj: [[f64; LANES]; 3],
    /// The tangential and rolling springs: read, and written back.
    pub s: [[f64; LANES]; 3],
    pub th: [[f64; LANES]; 3],
    /// Pair parameters.
    pub k_n: [f64; LANES],
    pub k_t: [f64; LANES],
    pub damp: [f64; LANES],
    pub ct: [f64; LANES],
    pub mu_s: [f64; LANES],
    pub mu_r: [f64; LANES],
    /// Results: force on i, torques on i and j, overlap, and whether the pair is in contact.
    pub f: [[f64; LANES]; 3],
    pub tp: [[f64; LANES]; 3],
    pub tn: [[f64; LANES]; 3],
    pub x: [f64; LANES],
    pub ok: [bool; LANES],
}

impl Batch {
    /// An empty batch, boxed (it is too large for a comfortable stack frame).
    pub fn new() -> Box<Batch> {
        let z = [0.0; LANES];
        let z3 = [z; 3];
        Box::new(Batch {
            len: 0,
            kk: [0; LANES],
            i: [0; LANES],
            j: [0; LANES],
            d: z3,
            r2: [1.0; LANES],
            ri: z,
            rj: z,
            mi: [1.0; LANES],
            mj: [1.0; LANES],
            dv: z3,
            wi: z3,
            wj: z3,
            s: z3,
            th: z3,
            k_n: z,
            k_t: z,
            damp: z,
            ct: z,
            mu_s: z,
            mu_r: z,
            f: z3,
            tp: z3,
            tn: z3,
            x: z,
            ok: [false; LANES],
        })
    }
}

/// The vector width of the contact arithmetic ([`crate::simd::arithmetic_level`]).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Width {
    Base,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

fn width() -> Width {
    match crate::simd::arithmetic_level() {
        #[cfg(target_arch = "x86_64")]
        crate::simd::Level::Avx512 => Width::Avx512,
        #[cfg(target_arch = "x86_64")]
        crate::simd::Level::Avx2 => Width::Avx2,
        _ => Width::Base,
    }
}

/// The filled lanes' contacts (and those after them up to a multiple of eight). `FRICTION`:
/// the tangential spring is on; `TRUNCATE`: on overflow it is truncated to the Coulomb limit
/// (else reset to zero); `ROLL`: the rolling spring is on; `HERTZ`: the normal law is Hertz's
/// (else Hooke's); `WALL`: the lanes are wall contacts, their geometry given ([`Batch`]'s
/// `d`, `r2`, `rj` hold the normal, the overlap and the moment arm, `ri` and `mi` the
/// particle's radius and mass, `wj` the wall's spin).
pub(super) fn compute<const FRICTION: bool, const TRUNCATE: bool, const ROLL: bool, const HERTZ: bool, const WALL: bool>(b: &mut Batch, dt: f64) {
    match width() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the machine has the feature (checked at run time).
        Width::Avx512 => unsafe { compute_avx512::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, dt) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: likewise.
        Width::Avx2 => unsafe { compute_avx2::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, dt) },
        Width::Base => lanes::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, dt),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn compute_avx512<const FRICTION: bool, const TRUNCATE: bool, const ROLL: bool, const HERTZ: bool, const WALL: bool>(b: &mut Batch, dt: f64) {
    lanes::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, dt)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn compute_avx2<const FRICTION: bool, const TRUNCATE: bool, const ROLL: bool, const HERTZ: bool, const WALL: bool>(b: &mut Batch, dt: f64) {
    lanes::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, dt)
}

/// The gather of eight consecutive entries at once (an open box, no inert particles): the
/// scalar gather's reach test for each (d = x_i - x_j, its square as `norm_squared` sums it,
/// below the square of the sum of the two particles' reach radii, both from the records `xr`),
/// and the entries within
/// reach appended, in entry order, as lanes (`kk` from `kk0`, i, j, d, r^2). `nbr` and `owner`
/// hold the eight entries' j and i. With `springs`, the eight entries' tangential springs
/// (their history, when it is the spring alone), the kept lanes' are appended to `b.s` likewise
/// and all eight cleared. Returns false, appending nothing, if an index lies outside `xr` (or
/// `xr` holds more than 2^31 / 4 particles); needs room for eight more lanes.
///
/// # Safety
/// The machine has AVX-512 F and VL ([`gather_width`] 8).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
pub(super) unsafe fn gather8(xr: &[Reach], nbr: &[u32; 8], owner: &[u32; 8], kk0: u32, springs: Option<&mut [f64; 24]>, b: &mut Batch) -> bool {
    use std::arch::x86_64::*;
    let n = xr.len();
    assert!(b.len + 8 <= LANES);
    if n > (i32::MAX / 4) as usize {
        return false; // four times an index would not fit the gathers' 32-bit offsets
    }
    // SAFETY (every block below): the loads and stores stay within `nbr`, `owner` and `xr`
    // (every index is checked below n) and the batch (eight lanes of room, asserted).
    unsafe {
        let vj = _mm256_loadu_si256(nbr.as_ptr() as *const __m256i);
        let vi = _mm256_loadu_si256(owner.as_ptr() as *const __m256i);
        let nn = _mm256_set1_epi32(n as i32);
        if (_mm256_cmpge_epu32_mask(vj, nn) | _mm256_cmpge_epu32_mask(vi, nn)) != 0 {
            return false;
        }
        let (j4, i4) = (_mm256_slli_epi32::<2>(vj), _mm256_slli_epi32::<2>(vi));
        let p = xr.as_ptr() as *const f64;
        let dx = _mm512_sub_pd(_mm512_i32gather_pd::<8>(i4, p), _mm512_i32gather_pd::<8>(j4, p));
        let dy = _mm512_sub_pd(_mm512_i32gather_pd::<8>(i4, p.add(1)), _mm512_i32gather_pd::<8>(j4, p.add(1)));
        let dz = _mm512_sub_pd(_mm512_i32gather_pd::<8>(i4, p.add(2)), _mm512_i32gather_pd::<8>(j4, p.add(2)));
        let r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
        let rs = _mm512_add_pd(_mm512_i32gather_pd::<8>(i4, p.add(3)), _mm512_i32gather_pd::<8>(j4, p.add(3)));
        let keep = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, _mm512_mul_pd(rs, rs));
        let l = b.len;
        let kk = _mm256_add_epi32(_mm256_set1_epi32(kk0 as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        _mm256_mask_compressstoreu_epi32(b.kk.as_mut_ptr().add(l) as *mut _, keep, kk);
        _mm256_mask_compressstoreu_epi32(b.i.as_mut_ptr().add(l) as *mut _, keep, vi);
        _mm256_mask_compressstoreu_epi32(b.j.as_mut_ptr().add(l) as *mut _, keep, vj);
        _mm512_mask_compressstoreu_pd(b.d[0].as_mut_ptr().add(l) as *mut _, keep, dx);
        _mm512_mask_compressstoreu_pd(b.d[1].as_mut_ptr().add(l) as *mut _, keep, dy);
        _mm512_mask_compressstoreu_pd(b.d[2].as_mut_ptr().add(l) as *mut _, keep, dz);
        _mm512_mask_compressstoreu_pd(b.r2.as_mut_ptr().add(l) as *mut _, keep, r2);
        if let Some(sp) = springs {
            let p = sp.as_mut_ptr();
            if keep != 0 {
                let r = [_mm512_loadu_pd(p), _mm512_loadu_pd(p.add(8)), _mm512_loadu_pd(p.add(16))];
                for (c, s) in b.s.iter_mut().enumerate() {
                    _mm512_mask_compressstoreu_pd(s.as_mut_ptr().add(l) as *mut _, keep, crate::simd::component(&r, c));
                }
            }
            let z = _mm512_setzero_pd();
            for o in [0, 8, 16] {
                _mm512_storeu_pd(p.add(o), z);
            }
        }
        b.len = l + keep.count_ones() as usize;
    }
    true
}

/// What [`fetch8`] reads: the particles' arrays and the pair table.
#[cfg(target_arch = "x86_64")]
pub(super) struct Inputs<'a> {
    /// Dashpot velocities and angular velocities.
    pub vel: &'a [V3],
    pub omega: &'a [V3],
    /// Radii, masses and material indices.
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub material: &'a [u32],
    /// [`crate::material::PairTable::pairs`].
    pub table: (&'a [PairParams], usize),
}

/// The rest of the inputs of lanes `l..l + 8` (those below `b.len`), as the scalar fetch in the
/// flush takes them: v_i - v_j, w_i, w_j, radii, masses and the pair's parameters. Returns false
/// if an index lies outside its array or the arrays are too long for 32-bit offsets (the scalar
/// fetch then fills these lanes).
///
/// # Safety
/// The machine has AVX-512 F and VL ([`gather_width`] 8).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
pub(super) unsafe fn fetch8(x: &Inputs, l: usize, b: &mut Batch) -> bool {
    use std::arch::x86_64::*;
    use std::mem::{offset_of, size_of};
    let n = x.vel.len().min(x.omega.len()).min(x.radius.len()).min(x.mass.len()).min(x.material.len());
    let (params, nm) = x.table;
    const STRIDE: usize = size_of::<PairParams>() / 8;
    assert!(l + 8 <= LANES);
    if n > (i32::MAX / 3) as usize || params.len() > i32::MAX as usize / STRIDE {
        return false; // the offsets would not fit the gathers' 32-bit indices
    }
    let live = if b.len >= l + 8 { 0xff } else { ((1u32 << (b.len - l)) - 1) as u8 };
    // SAFETY (every block below): loads and stores stay within the batch's lanes l..l + 8 and
    // within the arrays (every index of a live lane is checked below its array's length; the
    // other lanes load nothing).
    unsafe {
        let vi = _mm256_loadu_si256(b.i.as_ptr().add(l) as *const __m256i);
        let vj = _mm256_loadu_si256(b.j.as_ptr().add(l) as *const __m256i);
        let nn = _mm256_set1_epi32(n as i32);
        if (_mm256_mask_cmpge_epu32_mask(live, vi, nn) | _mm256_mask_cmpge_epu32_mask(live, vj, nn)) != 0 {
            return false;
        }
        let z = _mm512_setzero_pd();
        let g = |idx: __m256i, base: *const f64| _mm512_mask_i32gather_pd::<8>(z, live, idx, base);
        let (i3, j3) = (_mm256_add_epi32(vi, _mm256_add_epi32(vi, vi)), _mm256_add_epi32(vj, _mm256_add_epi32(vj, vj)));
        let (v, w) = (x.vel.as_ptr() as *const f64, x.omega.as_ptr() as *const f64);
        for a in 0..3 {
            _mm512_storeu_pd(b.dv[a].as_mut_ptr().add(l), _mm512_sub_pd(g(i3, v.add(a)), g(j3, v.add(a))));
            _mm512_storeu_pd(b.wi[a].as_mut_ptr().add(l), g(i3, w.add(a)));
            _mm512_storeu_pd(b.wj[a].as_mut_ptr().add(l), g(j3, w.add(a)));
        }
        let (r, m) = (x.radius.as_ptr(), x.mass.as_ptr());
        _mm512_storeu_pd(b.ri.as_mut_ptr().add(l), g(vi, r));
        _mm512_storeu_pd(b.rj.as_mut_ptr().add(l), g(vj, r));
        _mm512_storeu_pd(b.mi.as_mut_ptr().add(l), g(vi, m));
        _mm512_storeu_pd(b.mj.as_mut_ptr().add(l), g(vj, m));
        if let [one] = params {
            // one material: every lane has the same parameters (no gathers)
            _mm512_storeu_pd(b.k_n.as_mut_ptr().add(l), _mm512_set1_pd(one.k_n));
            _mm512_storeu_pd(b.k_t.as_mut_ptr().add(l), _mm512_set1_pd(one.k_t));
            _mm512_storeu_pd(b.damp.as_mut_ptr().add(l), _mm512_set1_pd(one.damp_n));
            _mm512_storeu_pd(b.ct.as_mut_ptr().add(l), _mm512_set1_pd(one.ct_frac));
            _mm512_storeu_pd(b.mu_s.as_mut_ptr().add(l), _mm512_set1_pd(one.mu_s));
            _mm512_storeu_pd(b.mu_r.as_mut_ptr().add(l), _mm512_set1_pd(one.mu_r));
            return true;
        }
        let mat = x.material.as_ptr() as *const i32;
        let zi = _mm256_setzero_si256();
        let (ma, mb) = (_mm256_mmask_i32gather_epi32::<4>(zi, live, vi, mat), _mm256_mmask_i32gather_epi32::<4>(zi, live, vj, mat));
        let pe = _mm256_add_epi32(_mm256_mullo_epi32(ma, _mm256_set1_epi32(nm as i32)), mb);
        if _mm256_mask_cmpge_epu32_mask(live, pe, _mm256_set1_epi32(params.len() as i32)) != 0 {
            return false;
        }
        let ps = _mm256_mullo_epi32(pe, _mm256_set1_epi32(STRIDE as i32));
        let p = params.as_ptr() as *const f64;
        let field = |off: usize| g(ps, p.add(off / 8));
        _mm512_storeu_pd(b.k_n.as_mut_ptr().add(l), field(offset_of!(PairParams, k_n)));
        _mm512_storeu_pd(b.k_t.as_mut_ptr().add(l), field(offset_of!(PairParams, k_t)));
        _mm512_storeu_pd(b.damp.as_mut_ptr().add(l), field(offset_of!(PairParams, damp_n)));
        _mm512_storeu_pd(b.ct.as_mut_ptr().add(l), field(offset_of!(PairParams, ct_frac)));
        _mm512_storeu_pd(b.mu_s.as_mut_ptr().add(l), field(offset_of!(PairParams, mu_s)));
        _mm512_storeu_pd(b.mu_r.as_mut_ptr().add(l), field(offset_of!(PairParams, mu_r)));
    }
    true
}

/// The widths of the vector gather and fetch the machine runs ([`crate::simd::level`]): 8 entries at a time
/// ([`gather8`], [`fetch8`]) under AVX-512 F and VL, 4 ([`gather4`], [`fetch4`]) under AVX2, else
/// 0 (the entry-by-entry code).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(super) fn gather_width() -> usize {
    match crate::simd::level() {
        crate::simd::Level::Avx512 => 8,
        crate::simd::Level::Avx2 => 4,
        crate::simd::Level::Off => 0,
    }
}

/// [`gather8`] for four consecutive entries, under AVX2 (machines without AVX-512): the same
/// reach test, on positions and reach radii read from the [`Reach`] records by one aligned load
/// each and a transpose ([`crate::simd::columns4`]), the kept
/// entries moved to the front of each register by a permutation
/// ([`crate::simd::compress4_pd`]) and stored whole (the lanes after `b.len` are don't-cares, as
/// in the entry-by-entry gather). With `springs`, the four entries' tangential springs likewise,
/// and all four cleared. Returns false, appending nothing, if an index lies outside `xr`; needs
/// room for four more lanes.
///
/// # Safety
/// The machine has AVX2 ([`gather_width`] 4 or more).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn gather4(xr: &[Reach], nbr: &[u32; 4], owner: &[u32; 4], kk0: u32, springs: Option<&mut [f64; 12]>, b: &mut Batch) -> bool {
    use crate::simd::{all_below8, columns4, compress4_epi32, compress4_pd};
    use std::arch::x86_64::*;
    assert!(b.len + 4 <= LANES);
    // SAFETY (every block below): the loads and stores stay within `nbr`, `owner` and `xr`
    // (every index is checked below its length; its records are 32-byte aligned) and the batch
    // (four lanes of room, asserted).
    unsafe {
        let vj = _mm_loadu_si128(nbr.as_ptr() as *const __m128i);
        let vi = _mm_loadu_si128(owner.as_ptr() as *const __m128i);
        if !all_below8(vi, vj, xr.len()) {
            return false;
        }
        let p = xr.as_ptr() as *const f64;
        let (xi, xj) = (columns4(p, *owner), columns4(p, *nbr));
        let (dx, dy, dz) = (_mm256_sub_pd(xi[0], xj[0]), _mm256_sub_pd(xi[1], xj[1]), _mm256_sub_pd(xi[2], xj[2]));
        let r2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
        let rs = _mm256_add_pd(xi[3], xj[3]);
        let keep = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(rs, rs)));
        let l = b.len;
        let kk = _mm_add_epi32(_mm_set1_epi32(kk0 as i32), _mm_setr_epi32(0, 1, 2, 3));
        _mm_storeu_si128(b.kk.as_mut_ptr().add(l) as *mut _, compress4_epi32(kk, keep));
        _mm_storeu_si128(b.i.as_mut_ptr().add(l) as *mut _, compress4_epi32(vi, keep));
        _mm_storeu_si128(b.j.as_mut_ptr().add(l) as *mut _, compress4_epi32(vj, keep));
        _mm256_storeu_pd(b.d[0].as_mut_ptr().add(l), compress4_pd(dx, keep));
        _mm256_storeu_pd(b.d[1].as_mut_ptr().add(l), compress4_pd(dy, keep));
        _mm256_storeu_pd(b.d[2].as_mut_ptr().add(l), compress4_pd(dz, keep));
        _mm256_storeu_pd(b.r2.as_mut_ptr().add(l), compress4_pd(r2, keep));
        if let Some(sp) = springs {
            let p = sp.as_mut_ptr();
            // without a branch on `keep` (which no predictor guesses; the springs' lines are
            // fetched for the clears below anyway): the lanes past the kept ones are
            // don't-cares. On the settle scene (Zen 3) the pair pass took 11% less time in
            // segments B and C. `gather8` keeps its branch: its compress stores cost more, and
            // no AVX-512 machine was at hand to measure it.
            let r = [_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4)), _mm256_loadu_pd(p.add(8))];
            for (c, s) in b.s.iter_mut().enumerate() {
                _mm256_storeu_pd(s.as_mut_ptr().add(l), compress4_pd(crate::simd::component4(&r, c), keep));
            }
            let z = _mm256_setzero_pd();
            for o in [0, 4, 8] {
                _mm256_storeu_pd(p.add(o), z);
            }
        }
        b.len = l + keep.count_ones() as usize;
    }
    true
}

/// The kept lanes' other inputs ([`fetch8`] or [`fetch4`] by [`gather_width`]) from lane 0 on,
/// as far as the vector fetch goes; returns the first lane it did not fill (`b.len` unless an
/// index was out of range: the scalar fetch fills the rest).
///
/// # Safety
/// The machine has the features of the width ([`gather_width`] 8 or 4).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn fetch_lanes(x: &Inputs, b: &mut Batch) -> usize {
    let width = gather_width();
    let mut l = 0;
    // SAFETY: the caller's promise
    while l < b.len
        && unsafe {
            if width == 8 {
                fetch8(x, l, b)
            } else {
                fetch4(x, l, b)
            }
        }
    {
        l += width;
    }
    l.min(b.len)
}

/// [`fetch8`] for lanes `l..l + 4` (those below `b.len`), under AVX2: the same inputs, by row
/// loads and transposes ([`crate::simd::rows4`]; the hardware gathers of `fetch8` cost more on
/// AMD's Zen 3 than the scalar fetch). Returns false if an index lies outside its array (the
/// scalar fetch then fills these lanes).
///
/// # Safety
/// The machine has AVX2 ([`gather_width`] 4 or more).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn fetch4(x: &Inputs, l: usize, b: &mut Batch) -> bool {
    use crate::simd::{pick4, rows4};
    use std::arch::x86_64::*;
    use std::mem::{offset_of, size_of};
    let n = x.vel.len().min(x.omega.len()).min(x.radius.len()).min(x.mass.len()).min(x.material.len());
    let (params, nm) = x.table;
    const STRIDE: usize = size_of::<PairParams>() / 8;
    assert!(l + 4 <= LANES && l < b.len);
    if params.len() > u32::MAX as usize / STRIDE {
        return false; // the parameters' offsets would not fit 32 bits
    }
    // the lanes past b.len read lane l's particles (their results are not used)
    let count = b.len - l;
    let lane = |ix: &[u32; LANES], k: usize| if k < count { ix[l + k] } else { ix[l] };
    let (ii, jj) = ([0, 1, 2, 3].map(|k| lane(&b.i, k)), [0, 1, 2, 3].map(|k| lane(&b.j, k)));
    if ii.iter().chain(&jj).any(|&k| k as usize >= n) {
        return false;
    }
    // SAFETY (every block below): loads and stores stay within the batch's lanes l..l + 4 and
    // within the arrays (every index is checked below its array's length).
    unsafe {
        let (v, w) = (x.vel.as_ptr() as *const f64, x.omega.as_ptr() as *const f64);
        let (vi, vj, wi, wj) = (rows4(v, ii), rows4(v, jj), rows4(w, ii), rows4(w, jj));
        for a in 0..3 {
            _mm256_storeu_pd(b.dv[a].as_mut_ptr().add(l), _mm256_sub_pd(vi[a], vj[a]));
            _mm256_storeu_pd(b.wi[a].as_mut_ptr().add(l), wi[a]);
            _mm256_storeu_pd(b.wj[a].as_mut_ptr().add(l), wj[a]);
        }
        let (r, m) = (x.radius.as_ptr(), x.mass.as_ptr());
        _mm256_storeu_pd(b.ri.as_mut_ptr().add(l), pick4(r, ii));
        _mm256_storeu_pd(b.rj.as_mut_ptr().add(l), pick4(r, jj));
        _mm256_storeu_pd(b.mi.as_mut_ptr().add(l), pick4(m, ii));
        _mm256_storeu_pd(b.mj.as_mut_ptr().add(l), pick4(m, jj));
        if let [one] = params {
            // one material: every lane has the same parameters (no gathers)
            _mm256_storeu_pd(b.k_n.as_mut_ptr().add(l), _mm256_set1_pd(one.k_n));
            _mm256_storeu_pd(b.k_t.as_mut_ptr().add(l), _mm256_set1_pd(one.k_t));
            _mm256_storeu_pd(b.damp.as_mut_ptr().add(l), _mm256_set1_pd(one.damp_n));
            _mm256_storeu_pd(b.ct.as_mut_ptr().add(l), _mm256_set1_pd(one.ct_frac));
            _mm256_storeu_pd(b.mu_s.as_mut_ptr().add(l), _mm256_set1_pd(one.mu_s));
            _mm256_storeu_pd(b.mu_r.as_mut_ptr().add(l), _mm256_set1_pd(one.mu_r));
            return true;
        }
        let pe = [0, 1, 2, 3].map(|k| x.material[ii[k] as usize] as usize * nm + x.material[jj[k] as usize] as usize);
        if pe.iter().any(|&e| e >= params.len()) {
            return false;
        }
        let ps = pe.map(|e| (e * STRIDE) as u32);
        let p = params.as_ptr() as *const f64;
        let field = |off: usize| pick4(p.add(off / 8), ps);
        _mm256_storeu_pd(b.k_n.as_mut_ptr().add(l), field(offset_of!(PairParams, k_n)));
        _mm256_storeu_pd(b.k_t.as_mut_ptr().add(l), field(offset_of!(PairParams, k_t)));
        _mm256_storeu_pd(b.damp.as_mut_ptr().add(l), field(offset_of!(PairParams, damp_n)));
        _mm256_storeu_pd(b.ct.as_mut_ptr().add(l), field(offset_of!(PairParams, ct_frac)));
        _mm256_storeu_pd(b.mu_s.as_mut_ptr().add(l), field(offset_of!(PairParams, mu_s)));
        _mm256_storeu_pd(b.mu_r.as_mut_ptr().add(l), field(offset_of!(PairParams, mu_r)));
    }
    true
}

/// `if c { a } else { b }`, which the vectorised loop computes as a select.
#[inline(always)]
fn sel(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

/// A force or torque scaled down to length `limit` if longer (the Coulomb limit of the scalar
/// laws, in their operations); also whether it was.
#[inline(always)]
fn clip(v: [f64; 3], limit: f64) -> ([f64; 3], bool) {
    let v2 = (v[0] * v[0] + v[1] * v[1]) + v[2] * v[2];
    let over = v2 > limit * limit;
    let scale = limit / v2.sqrt();
    (v.map(|c| sel(over, c * scale, c)), over)
}

/// `into_plane` of the scalar laws: (x, y, z) turned into the plane normal to n, its length kept.
#[inline(always)]
fn into_plane(x: f64, y: f64, z: f64, nx: f64, ny: f64, nz: f64) -> (f64, f64, f64) {
    let len2 = (x * x + y * y) + z * z;
    let sd = (x * nx + y * ny) + z * nz;
    let (px, py, pz) = (x - nx * sd, y - ny * sd, z - nz * sd);
    let lp2 = (px * px + py * py) + pz * pz;
    let sc = (len2 / lp2).sqrt();
    let keep = len2 == 0.0;
    let live = lp2 > 0.0;
    let pick = |c: f64, p: f64| sel(keep, c, sel(live, p * sc, 0.0));
    (pick(x, px), pick(y, py), pick(z, pz))
}

/// The scalar pass's `pair_geom`, `contact`, `Hooke`'s or `Hertz`'s `force` and `window`,
/// `TangentialSpring::force` and `RollingSpring::torque`, written per lane with selects for
/// branches.
#[inline(always)]
fn lanes<const FRICTION: bool, const TRUNCATE: bool, const ROLL: bool, const HERTZ: bool, const WALL: bool>(b: &mut Batch, dt: f64) {
    // the filled lanes, eight at a time (the lanes past `len` hold harmless numbers)
    for k0 in (0..b.len.min(LANES)).step_by(8) {
        lanes8::<FRICTION, TRUNCATE, ROLL, HERTZ, WALL>(b, k0.min(LANES - 8), dt);
    }
}

/// [`lanes`] for lanes `k0..k0 + 8`.
#[inline(always)]
fn lanes8<const FRICTION: bool, const TRUNCATE: bool, const ROLL: bool, const HERTZ: bool, const WALL: bool>(b: &mut Batch, k0: usize, dt: f64) {
    for k in k0..k0 + 8 {
        let (dx, dy, dz) = (b.d[0][k], b.d[1][k], b.d[2][k]);
        let r2 = b.r2[k];
        let (ri, rj) = (b.ri[k], b.rj[k]);
        let (mi, mj) = (b.mi[k], b.mj[k]);
        // geometry: a wall's as `Laws::wall` hands it to `contact` (the closest point's normal,
        // the overlap, the distance as the moment arm; the particle's radius and mass as the
        // reduced ones), or the pair's
        let (nx, ny, nz, x, lp, ln, mu, r_eff) = if WALL {
            (dx, dy, dz, r2, rj, 0.0, mi, ri)
        } else {
            let dist = r2.sqrt();
            let inv = dist * (1.0 / r2);
            let pos = dist > 0.0;
            let nx = if pos { dx * inv } else { 0.0 };
            let ny = if pos { dy * inv } else { 0.0 };
            let nz = if pos { dz * inv } else { 1.0 };
            let x = (ri + rj) - dist;
            (nx, ny, nz, x, ri - 0.5 * x, rj - 0.5 * x, mi * mj / (mi + mj), ri * rj / (ri + rj))
        };
        // u = dv + (n x w_i) l_p + (n x w_j) l_n
        let (wix, wiy, wiz) = (b.wi[0][k], b.wi[1][k], b.wi[2][k]);
        let (wjx, wjy, wjz) = (b.wj[0][k], b.wj[1][k], b.wj[2][k]);
        let ux = (b.dv[0][k] + (ny * wiz - nz * wiy) * lp) + (ny * wjz - nz * wjy) * ln;
        let uy = (b.dv[1][k] + (nz * wix - nx * wiz) * lp) + (nz * wjx - nx * wjz) * ln;
        let uz = (b.dv[2][k] + (nx * wiy - ny * wix) * lp) + (nx * wjy - ny * wjx) * ln;
        let vn = (ux * nx + uy * ny) + uz * nz;
        let x0 = x + 0.5 * vn * dt;
        let x1 = x - 0.5 * vn * dt;
        let full = x0 >= 0.0 && x1 >= 0.0 && x > 0.0;
        let ok = full || (x0.max(x1) > 0.0 && dt > 0.0);
        // normal force: the whole step's, or the window's (Normal::window for Hooke)
        let (k_n, damp) = (b.k_n[k], b.damp[k]);
        let (a, bb) = (x0.max(0.0), x1.max(0.0));
        // the total normal force, C_N, and the tangent stiffnesses k_T and dF/dx of the spring
        let (fnorm, c_n, k_t, k_n_t) = if HERTZ {
            // Hertz::force at the overlap (whole step) or at the window's mid-overlap
            let xs = if full { x } else { 0.5 * a.max(bb) };
            let ah = (r_eff * xs).sqrt();
            let c_n = damp * (mu * ah).sqrt();
            let f_full = k_n * ah * x - c_n * vn;
            let energy = |y: f64| 0.4 * k_n * (r_eff * y).sqrt() * y * y;
            let dissipation = |y: f64| 0.8 * damp * mu.sqrt() * (r_eff * y).sqrt().sqrt() * y;
            let f_el = (energy(bb) - energy(a)) / (x1 - x0);
            let f_d = (dissipation(bb) - dissipation(a)) / dt;
            (if full { f_full } else { f_el + f_d }, c_n, b.k_t[k] * ah, 1.5 * k_n * ah)
        } else {
            let c_n = damp * mu.sqrt();
            let f_full = k_n * x - c_n * vn;
            let f_el = (0.5 * k_n * bb * bb - 0.5 * k_n * a * a) / (x1 - x0);
            let f_d = (c_n * bb - c_n * a) / dt;
            (if full { f_full } else { f_el + f_d }, c_n, b.k_t[k], k_n)
        };
        // tangential spring
        let mut ft = [0.0; 3];
        if FRICTION {
            let ut = [ux - nx * vn, uy - ny * vn, uz - nz * vn];
            let r = into_plane(b.s[0][k], b.s[1][k], b.s[2][k], nx, ny, nz);
            let q = [r.0 + ut[0] * dt, r.1 + ut[1] * dt, r.2 + ut[2] * dt];
            let c_t = b.ct[k] * c_n;
            let over;
            (ft, over) = clip([0, 1, 2].map(|a| -q[a] * k_t - ut[a] * c_t), b.mu_s[k] * fnorm.max(0.0));
            let (inv_kt, cut) = (-1.0 / k_t, TRUNCATE && k_t > 0.0);
            for a in 0..3 {
                b.s[a][k] = sel(over, sel(cut, (ft[a] + ut[a] * c_t) * inv_kt, 0.0), q[a]);
            }
        }
        let [fx, fy, fz] = ft;
        // rolling spring (the twisting torque, off, adds zero)
        let mut m = [0.0; 3];
        if ROLL {
            let (wrx, wry, wrz) = (wix - wjx, wiy - wjy, wiz - wjz);
            let wd = (wrx * nx + wry * ny) + wrz * nz;
            let pw = [wrx - nx * wd, wry - ny * wd, wrz - nz * wd];
            let r = into_plane(b.th[0][k], b.th[1][k], b.th[2][k], nx, ny, nz);
            let t = [r.0 + pw[0] * dt, r.1 + pw[1] * dt, r.2 + pw[2] * dt];
            let mu_r = b.mu_r[k];
            let k_r = 2.25 * mu_r * mu_r * r_eff * r_eff * k_n_t;
            let over;
            (m, over) = clip(t.map(|c| -c * k_r), mu_r * r_eff * fnorm.max(0.0));
            let (inv_kr, cut) = (-1.0 / k_r, k_r > 0.0);
            for a in 0..3 {
                b.th[a][k] = sel(over, sel(cut, m[a] * inv_kr, 0.0), t[a]);
            }
        }
        let [mx, my, mz] = m;
        let (mx, my, mz) = (mx + 0.0, my + 0.0, mz + 0.0);
        // totals: F = n F_N + F_T; M_i = M - l_p (n x F_T), M_j = -M - l_n (n x F_T)
        let (cx, cy, cz) = (ny * fz - nz * fy, nz * fx - nx * fz, nx * fy - ny * fx);
        b.f[0][k] = nx * fnorm + fx;
        b.f[1][k] = ny * fnorm + fy;
        b.f[2][k] = nz * fnorm + fz;
        b.tp[0][k] = mx - cx * lp;
        b.tp[1][k] = my - cy * lp;
        b.tp[2][k] = mz - cz * lp;
        b.tn[0][k] = -mx - cx * ln;
        b.tn[1][k] = -my - cy * ln;
        b.tn[2][k] = -mz - cz * ln;
        b.x[k] = x;
        b.ok[k] = ok;
    }
}

/// A lane's results as the scalar pass's record.
#[inline(always)]
pub(super) fn out(b: &Batch, k: usize) -> (V3, V3, V3) {
    (V3::new(b.f[0][k], b.f[1][k], b.f[2][k]), V3::new(b.tp[0][k], b.tp[1][k], b.tp[2][k]), V3::new(b.tn[0][k], b.tn[1][k], b.tn[2][k]))
}
