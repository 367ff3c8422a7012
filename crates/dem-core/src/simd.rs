//! Small AVX-512 helpers shared by the vector paths ([`crate::integrate::ss::kick8`], the pair
//! pass's gather).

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
