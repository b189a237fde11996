//! The distance filter of `Candidates::within` in AVX2 intrinsics: eight candidates compared
//! at once, the same candidates kept in the same order as the portable filter.

use std::arch::x86_64::*;

use super::Candidates;

/// [`Candidates::within`], eight candidates compared at once and the near ones taken from
/// the comparison's bit mask in order; the squared distance added as the portable filter
/// adds it.
#[target_feature(enable = "avx2")]
pub(super) fn within(c: &Candidates, p: [f32; 3], me: u32, reach2: f32, out: &mut Vec<u32>) {
    let n = c.slot.len();
    assert!(c.x.len() == n && c.y.len() == n && c.z.len() == n);
    let whole = n / 8 * 8;
    let (px, py, pz, r2) = (_mm256_set1_ps(p[0]), _mm256_set1_ps(p[1]), _mm256_set1_ps(p[2]), _mm256_set1_ps(reach2));
    let me_lanes = _mm256_set1_epi32(me as i32);
    for s in (0..whole).step_by(8) {
        // SAFETY: s + 8 <= n, the length of every array read.
        let (xs, ys, zs, slots) = unsafe {
            (
                _mm256_loadu_ps(c.x.as_ptr().add(s)),
                _mm256_loadu_ps(c.y.as_ptr().add(s)),
                _mm256_loadu_ps(c.z.as_ptr().add(s)),
                _mm256_loadu_si256(c.slot.as_ptr().add(s).cast()),
            )
        };
        let (dx, dy, dz) = (_mm256_sub_ps(px, xs), _mm256_sub_ps(py, ys), _mm256_sub_ps(pz, zs));
        let d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
        let near = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, r2);
        let same = _mm256_castsi256_ps(_mm256_cmpeq_epi32(slots, me_lanes));
        let mut mask = _mm256_movemask_ps(_mm256_andnot_ps(same, near)) as u32;
        while mask != 0 {
            out.push(c.slot[s + mask.trailing_zeros() as usize]);
            mask &= mask - 1;
        }
    }
    c.within_from(whole, p, me, reach2, out);
}
