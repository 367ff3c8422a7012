//! Small helpers shared by the vector paths ([`crate::integrate::ss::kick8`] and `kick4`, the
//! pair pass's gathers): AVX-512 ones, and AVX2 ones for machines without AVX-512 (AMD's Zen 3
//! and older, Intel's client cores).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// component4 against the plain definition.
    #[test]
    fn avx2_helpers_sort() {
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
        }
    }
}
