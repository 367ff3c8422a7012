//! Small helpers shared by the vector paths ([`crate::integrate::ss::kick8`] and `kick4`, the
//! pair pass's gathers): AVX-512 ones, and AVX2 ones for machines without AVX-512 (AMD's Zen 3
//! and older, Intel's client cores).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// The vector instruction sets the vector paths use, best last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// The scalar code (and what the compiler vectorises for the baseline target).
    Off,
    /// AVX2: four lanes of f64.
    Avx2,
    /// AVX-512 F and VL: eight lanes.
    Avx512,
}

impl Level {
    /// Its name, as `DEM_SIMD` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Level::Off => "off",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }
}

/// The level the vector paths that move data use here (the gathers of the pair pass, the
/// kicks), checked once: [`preferred`] for the machine, or the one the environment variable
/// `DEM_SIMD` (`avx512`, `avx2` or `off`) names, if the machine has it (else the best it has),
/// so the paths can be compared on one machine. Every level gives bit-identical results.
pub fn level() -> Level {
    static L: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
    *L.get_or_init(|| asked().unwrap_or_else(|| preferred(machine_level())))
}

/// The level the contact arithmetic is compiled for (the lanes of a batch, gathered already):
/// the best the machine has, or the one `DEM_SIMD` names. It gives the same bits at every level
/// (no fused multiply-adds are formed). On AMD's Zen 5 AVX-512 arithmetic behind the AVX2
/// gathers ran the pair pass in 0.86 of the time of AVX2 throughout (segment C of the settle
/// scene, one thread, four runs each in turn: 0.304-0.323 s against 0.354-0.366 s).
pub fn arithmetic_level() -> Level {
    static L: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
    *L.get_or_init(|| asked().unwrap_or_else(machine_level))
}

/// The levels in use, as the CLI's summary names them: `avx2`, or `avx2 (arithmetic avx512)`
/// where the two differ.
pub fn describe() -> String {
    let (data, arith) = (level(), arithmetic_level());
    if data == arith {
        data.name().to_string()
    } else {
        format!("{} (arithmetic {})", data.name(), arith.name())
    }
}

/// The level `DEM_SIMD` names, as far as the machine has it; `None` if it is not set.
fn asked() -> Option<Level> {
    let have = machine_level();
    let v = std::env::var("DEM_SIMD").ok()?;
    match [Level::Off, Level::Avx2, Level::Avx512].into_iter().find(|l| l.name() == v.trim()) {
        Some(asked) => Some(asked.min(have)),
        None => {
            static WARNED: std::sync::Once = std::sync::Once::new();
            WARNED.call_once(|| eprintln!("warning: DEM_SIMD={v:?} is not one of avx512, avx2, off; using the machine's best"));
            None
        }
    }
}

/// The quicker level for moving data on this machine, of those it has: AVX2 on AMD's cores with
/// AVX-512 (Zen 4 and 5), whose hardware gathers, which the AVX-512 paths use, cost more than
/// the AVX2 paths' row loads (Zen 5, segment C of the settle scene, one thread, quickest of four
/// runs each: the pair pass 0.527 s against 0.604 s, the particle pass 0.130 s against 0.185 s);
/// else the best.
fn preferred(have: Level) -> Level {
    if have == Level::Avx512 && amd() {
        Level::Avx2
    } else {
        have
    }
}

/// The processor is AMD's (its CPUID vendor string).
fn amd() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        let r = __cpuid(0); // leaf 0: the vendor string
        let mut vendor = [0u8; 12];
        for (k, w) in [r.ebx, r.edx, r.ecx].into_iter().enumerate() {
            vendor[4 * k..4 * k + 4].copy_from_slice(&w.to_le_bytes());
        }
        &vendor == b"AuthenticAMD"
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The best level the machine has.
fn machine_level() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::is_x86_feature_detected!("avx2");
        if avx2 && std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512vl") {
            return Level::Avx512;
        }
        if avx2 {
            return Level::Avx2;
        }
    }
    Level::Off
}

/// Component `c` (0, 1, 2) of eight consecutive 3-vectors held as 24 numbers in three registers
/// (`r[0]` the first eight numbers): lane k of the result is component c of vector k. Number
/// 3 k + c comes from registers 0 and 1 by one permutation, then with register 2 by another.
///
/// # Safety
/// The machine has AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) unsafe fn component(r: &[__m512d; 3], c: usize) -> __m512d {
    static FIRST: [[i64; 8]; 3] = [[0, 3, 6, 9, 12, 15, 0, 0], [1, 4, 7, 10, 13, 0, 0, 0], [2, 5, 8, 11, 14, 0, 0, 0]];
    static THEN: [[i64; 8]; 3] = [[0, 1, 2, 3, 4, 5, 10, 13], [0, 1, 2, 3, 4, 8, 11, 14], [0, 1, 2, 3, 4, 9, 12, 15]];
    // SAFETY: the loads read the 8 numbers of a table row
    unsafe {
        let first = _mm512_permutex2var_pd(r[0], _mm512_loadu_si512(FIRST[c].as_ptr() as *const _), r[1]);
        _mm512_permutex2var_pd(first, _mm512_loadu_si512(THEN[c].as_ptr() as *const _), r[2])
    }
}

/// [`component`] for machines with AVX2 alone: component `c` of four consecutive 3-vectors held
/// as 12 numbers in three registers (x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3): two blends
/// bring the four into one register, a permutation puts them in order.
///
/// # Safety
/// The machine has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn component4(r: &[__m256d; 3], c: usize) -> __m256d {
    match c {
        // x0 x3 x2 x1
        0 => _mm256_permute4x64_pd::<0b01_10_11_00>(_mm256_blend_pd::<0b0010>(_mm256_blend_pd::<0b0100>(r[0], r[1]), r[2])),
        // y1 y0 y3 y2
        1 => _mm256_permute4x64_pd::<0b10_11_00_01>(_mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b1001>(r[0], r[1]), r[2])),
        // z2 z1 z0 z3
        _ => _mm256_permute4x64_pd::<0b11_00_01_10>(_mm256_blend_pd::<0b1001>(_mm256_blend_pd::<0b0010>(r[0], r[1]), r[2])),
    }
}

/// For a mask of four lanes (bit k: lane k kept), the 32-bit element indices that move the kept
/// lanes of four 64-bit numbers to the front in order (`_mm256_permutevar8x32_*`); the lanes
/// after them are don't-cares. Row `m` of [`COMPRESS32`] does the same for four 32-bit numbers.
#[cfg(target_arch = "x86_64")]
pub(crate) static COMPRESS64: [[u32; 8]; 16] = compress_table(true);
#[cfg(target_arch = "x86_64")]
pub(crate) static COMPRESS32: [[u32; 8]; 16] = compress_table(false);

#[cfg(target_arch = "x86_64")]
const fn compress_table(wide: bool) -> [[u32; 8]; 16] {
    let mut t = [[0u32; 8]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut k, mut o) = (0, 0);
        while k < 4 {
            if m & (1 << k) != 0 {
                if wide {
                    t[m][2 * o] = 2 * k as u32;
                    t[m][2 * o + 1] = 2 * k as u32 + 1;
                } else {
                    t[m][o] = k as u32;
                }
                o += 1;
            }
            k += 1;
        }
        m += 1;
    }
    t
}

/// The kept lanes (`mask`, bit k for lane k) of four 64-bit numbers, moved to the front in order.
///
/// # Safety
/// The machine has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn compress4_pd(q: __m256d, mask: i32) -> __m256d {
    // SAFETY: the load reads one table row (mask below 16)
    let idx = unsafe { _mm256_loadu_si256(COMPRESS64[(mask & 0xf) as usize].as_ptr() as *const __m256i) };
    _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(q), idx))
}

/// The kept lanes of four 32-bit numbers (the low half of `q`), moved to the front in order.
///
/// # Safety
/// The machine has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn compress4_epi32(q: __m128i, mask: i32) -> __m128i {
    // SAFETY: as above
    let idx = unsafe { _mm256_loadu_si256(COMPRESS32[(mask & 0xf) as usize].as_ptr() as *const __m256i) };
    _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castsi128_si256(q), idx))
}

/// Whether the eight 32-bit indices in `a` and `b` all lie below `n`: one unsigned comparison of
/// their largest, where a check index by index costs eight compares and branches.
///
/// # Safety
/// The machine has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn all_below8(a: __m128i, b: __m128i, n: usize) -> bool {
    let Some(last) = n.checked_sub(1) else { return false };
    let lim = _mm_set1_epi32(last.min(u32::MAX as usize) as u32 as i32);
    let m = _mm_max_epu32(a, b);
    _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_min_epu32(m, lim), m)) == 0xffff
}

/// The 3-vectors at `p[3 idx[k]..3 idx[k] + 3]` for k = 0..4, as registers of their x, y and z
/// components: the transpose done by the loads, with no permutation across the registers'
/// 128-bit halves. Vectors 0 and 2 (and 1 and 3) share a register, one in each half, x and y
/// loaded as a pair and z alone (so the last vector of an array reads nothing past it); one
/// unpack per component then interleaves them. On AMD's Zen 3 this is much cheaper than three
/// hardware gathers, and on Zen 1, where a permutation across the halves (`vperm2f128`) is
/// eight operations, than a 4 x 4 transpose of row loads.
///
/// # Safety
/// The machine has AVX2; every `p[3 idx[k] + c]`, c < 3, lies within one allocation.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn rows4(p: *const f64, idx: [u32; 4]) -> [__m256d; 3] {
    // SAFETY: each load reads numbers of one vector (the caller's promise)
    unsafe {
        let v = |k: usize| p.add(3 * idx[k] as usize);
        let pair = |a: usize, b: usize| _mm256_set_m128d(_mm_loadu_pd(v(b)), _mm_loadu_pd(v(a)));
        let single = |a: usize, b: usize| _mm256_set_m128d(_mm_load_sd(v(b).add(2)), _mm_load_sd(v(a).add(2)));
        let (xy02, xy13) = (pair(0, 2), pair(1, 3)); // x0 y0 | x2 y2, x1 y1 | x3 y3
        let (z02, z13) = (single(0, 2), single(1, 3)); // z0 0 | z2 0, z1 0 | z3 0
        [_mm256_unpacklo_pd(xy02, xy13), _mm256_unpackhi_pd(xy02, xy13), _mm256_unpacklo_pd(z02, z13)]
    }
}

/// The records `p[4 idx[k]..4 idx[k] + 4]` (k = 0..4) of four numbers each, 32-byte aligned,
/// as four registers of one number each: `[x, y, z, w]` of the four records, transposed by the
/// loads as in [`rows4`] (records 0 and 2, and 1 and 3, in the halves of a register; half
/// records loaded; one unpack per number).
///
/// # Safety
/// The machine has AVX2; `p` is 32-byte aligned and every record lies within one allocation.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn columns4(p: *const f64, idx: [u32; 4]) -> [__m256d; 4] {
    // SAFETY: each load reads half of one aligned record (the caller's promise)
    unsafe {
        let half = |k: usize, h: usize| _mm_load_pd(p.add(4 * idx[k] as usize + 2 * h));
        let pair = |a: usize, b: usize, h: usize| _mm256_set_m128d(half(b, h), half(a, h));
        let (xy02, xy13) = (pair(0, 2, 0), pair(1, 3, 0)); // x0 y0 | x2 y2, x1 y1 | x3 y3
        let (zw02, zw13) = (pair(0, 2, 1), pair(1, 3, 1)); // z0 w0 | z2 w2, z1 w1 | z3 w3
        [_mm256_unpacklo_pd(xy02, xy13), _mm256_unpackhi_pd(xy02, xy13), _mm256_unpacklo_pd(zw02, zw13), _mm256_unpackhi_pd(zw02, zw13)]
    }
}

/// `p[idx[k]]` for k = 0..4 as one register.
///
/// # Safety
/// The machine has AVX2; every `p[idx[k]]` lies within one allocation.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn pick4(p: *const f64, idx: [u32; 4]) -> __m256d {
    // SAFETY: the caller's promise
    unsafe { _mm256_setr_pd(*p.add(idx[0] as usize), *p.add(idx[1] as usize), *p.add(idx[2] as usize), *p.add(idx[3] as usize)) }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// component4, rows4, columns4, pick4 and the compress tables against the plain definitions.
    #[test]
    fn avx2_helpers_sort_and_compress() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 here: nothing to check");
            return;
        }
        let nums: Vec<f64> = (0..12).map(|k| k as f64).collect();
        unsafe {
            let r = [_mm256_loadu_pd(nums.as_ptr()), _mm256_loadu_pd(nums.as_ptr().add(4)), _mm256_loadu_pd(nums.as_ptr().add(8))];
            for c in 0..3 {
                let mut got = [0.0; 4];
                _mm256_storeu_pd(got.as_mut_ptr(), component4(&r, c));
                assert_eq!(got, [0, 1, 2, 3].map(|k| (3 * k + c) as f64), "component {c}");
            }
            let idx = [3u32, 0, 2, 3];
            let rows = rows4(nums.as_ptr(), idx);
            for (c, reg) in rows.iter().enumerate() {
                let mut got = [0.0; 4];
                _mm256_storeu_pd(got.as_mut_ptr(), *reg);
                assert_eq!(got, idx.map(|k| (3 * k as usize + c) as f64), "rows4, component {c}");
            }
            // five aligned records of four numbers
            #[repr(C, align(32))]
            struct Rec([f64; 4]);
            let recs: Vec<Rec> = (0..5).map(|k| Rec([0, 1, 2, 3].map(|c| (4 * k + c) as f64))).collect();
            let cols = columns4(recs.as_ptr() as *const f64, idx);
            for (c, reg) in cols.iter().enumerate() {
                let mut got = [0.0; 4];
                _mm256_storeu_pd(got.as_mut_ptr(), *reg);
                assert_eq!(got, idx.map(|k| (4 * k as usize + c) as f64), "columns4, number {c}");
            }
            let mut got = [0.0; 4];
            _mm256_storeu_pd(got.as_mut_ptr(), pick4(nums.as_ptr(), idx));
            assert_eq!(got, idx.map(|k| k as f64), "pick4");
            let q = _mm256_setr_pd(10.0, 11.0, 12.0, 13.0);
            let qi = _mm_setr_epi32(20, 21, 22, 23);
            for m in 0..16 {
                let kept: Vec<usize> = (0..4).filter(|k| m & (1 << k) != 0).collect();
                let (mut got, mut goti) = ([0.0; 4], [0i32; 4]);
                _mm256_storeu_pd(got.as_mut_ptr(), compress4_pd(q, m));
                _mm_storeu_si128(goti.as_mut_ptr() as *mut __m128i, compress4_epi32(qi, m));
                for (o, &k) in kept.iter().enumerate() {
                    assert_eq!((got[o], goti[o]), (10.0 + k as f64, 20 + k as i32), "mask {m:04b}, lane {o}");
                }
            }
        }
    }

    /// all_below8 against the index-by-index check, with indices at and past 2^31 (which a signed
    /// comparison would take for negative) and lengths of 0, 1 and past u32::MAX.
    #[test]
    fn avx2_index_check_is_the_plain_one() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 here: nothing to check");
            return;
        }
        let big = 1u32 << 31;
        let sets: [[u32; 8]; 5] = [
            [0, 1, 2, 3, 4, 5, 6, 7],
            [7, 0, 0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0, 0, 9],
            [big, 0, 0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0, 0, u32::MAX],
        ];
        for idx in sets {
            for n in [0usize, 1, 7, 8, 9, 10, big as usize, big as usize + 1, u32::MAX as usize, u32::MAX as usize + 1] {
                let plain = idx.iter().all(|&k| (k as usize) < n);
                let got = unsafe {
                    let (a, b) = (_mm_loadu_si128(idx.as_ptr() as *const __m128i), _mm_loadu_si128(idx.as_ptr().add(4) as *const __m128i));
                    all_below8(a, b, n)
                };
                assert_eq!(got, plain, "indices {idx:?}, n = {n}");
            }
        }
    }
}
