//! `WindowSums` in AVX2 intrinsics: `LaneSums`'s operations lane for lane, without fused
//! multiply–adds.

use std::arch::x86_64::*;

use super::{LANES, Lane, Reach, WindowSums};
use crate::sim::pairs::total;

pub(super) struct Sums {
    weight: __m256,
    v: [__m256; 3],
    a: [__m256; 3],
}

impl Default for Sums {
    #[inline(always)]
    fn default() -> Self {
        // SAFETY: only built in `Padded::smooth_column_avx2`, on a processor with AVX2.
        let zero = unsafe { _mm256_setzero_ps() };
        Self { weight: zero, v: [zero; 3], a: [zero; 3] }
    }
}

impl WindowSums for Sums {
    #[inline(always)]
    fn add(
        &mut self,
        zq: &[f32],
        fq: &[f32],
        zm: f32,
        h2: f32,
        reach: &Reach,
        (top_v, top_a): ([f32; 3], [f32; 3]),
    ) -> bool {
        assert!(zq.len() >= LANES && fq.len() >= LANES);
        // SAFETY: on a processor with AVX2 (see `default`); the loads read LANES values of
        // slices at least that long.
        unsafe {
            let dz = _mm256_sub_ps(_mm256_loadu_ps(zq.as_ptr()), _mm256_set1_ps(zm));
            let d2 = _mm256_add_ps(_mm256_set1_ps(h2), _mm256_mul_ps(dz, dz));
            let x = _mm256_mul_ps(_mm256_sqrt_ps(d2), _mm256_set1_ps(reach.inv_sigma));
            let x3 = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5), x), x), x);
            let kernel = _mm256_add_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), _mm256_mul_ps(_mm256_set1_ps(1.5), x)), x3);
            let in_reach = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, _mm256_set1_ps(reach.sigma2));
            let w = _mm256_and_ps(in_reach, kernel);
            self.weight = _mm256_add_ps(self.weight, w);
            let wf = _mm256_mul_ps(w, _mm256_loadu_ps(fq.as_ptr()));
            for k in 0..3 {
                self.v[k] = _mm256_add_ps(self.v[k], _mm256_mul_ps(_mm256_set1_ps(top_v[k]), wf));
                self.a[k] = _mm256_add_ps(self.a[k], _mm256_mul_ps(_mm256_set1_ps(top_a[k]), wf));
            }
            _mm256_movemask_ps(in_reach) >> (LANES - 1) != 0
        }
    }

    #[inline(always)]
    fn totals(self) -> (f32, [f32; 3], [f32; 3]) {
        let lanes = |r: __m256| -> Lane {
            let mut out = [0f32; LANES];
            // SAFETY: on a processor with AVX2; `out` holds LANES values.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), r) };
            out
        };
        (total(lanes(self.weight)), self.v.map(|r| total(lanes(r))), self.a.map(|r| total(lanes(r))))
    }
}
