//! The same sums in AVX2 intrinsics, lane for lane the operations of the portable build (no
//! fused multiply–add), so they round alike.

use std::arch::x86_64::*;

use super::{ForceScales, LANES, Lanes, NeighbourLists, Shepard};
use crate::sim::kernels::Kernels;

/// The kernels' constants, one per lane.
struct Constants {
    zero: __m256,
    one: __m256,
    four: __m256,
    h: __m256,
    inv_h: __m256,
    w: __m256,
    grad: __m256,
    visc_lap: __m256,
}

impl Constants {
    #[target_feature(enable = "avx2")]
    fn new(k: &Kernels) -> Self {
        Self {
            zero: _mm256_setzero_ps(),
            one: _mm256_set1_ps(1.0),
            four: _mm256_set1_ps(4.0),
            h: _mm256_set1_ps(k.h),
            inv_h: _mm256_set1_ps(k.inv_h),
            w: _mm256_set1_ps(k.w),
            grad: _mm256_set1_ps(k.grad),
            visc_lap: _mm256_set1_ps(k.visc_lap),
        }
    }

    /// [`Kernels::w_at`].
    #[inline]
    #[target_feature(enable = "avx2")]
    fn w_at(&self, r: __m256) -> __m256 {
        let q = _mm256_mul_ps(r, self.inv_h);
        let a = _mm256_max_ps(_mm256_sub_ps(self.one, q), self.zero);
        let w = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(self.w, a), a), a), a);
        _mm256_mul_ps(w, _mm256_add_ps(self.one, _mm256_mul_ps(self.four, q)))
    }

    /// [`Kernels::grad_over_r`].
    #[inline]
    #[target_feature(enable = "avx2")]
    fn grad_over_r(&self, r: __m256) -> __m256 {
        let a = _mm256_max_ps(_mm256_sub_ps(self.one, _mm256_mul_ps(r, self.inv_h)), self.zero);
        _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(self.grad, a), a), a)
    }

    /// [`Kernels::visc_laplacian`].
    #[inline]
    #[target_feature(enable = "avx2")]
    fn visc_laplacian(&self, r: __m256) -> __m256 {
        _mm256_mul_ps(self.visc_lap, _mm256_max_ps(_mm256_sub_ps(self.h, r), self.zero))
    }
}

/// [`super::total`] in vector form, the same additions in the same order: the halves
/// added (`a[q] + a[q + 4]`), then those two apart (`h[0] + h[2]`, `h[1] + h[3]`), then the two.
#[inline]
#[target_feature(enable = "avx2")]
fn total(a: __m256) -> f32 {
    let h = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps::<1>(a));
    let pair = _mm_add_ps(h, _mm_movehl_ps(h, h));
    _mm_cvtss_f32(_mm_add_ss(pair, _mm_movehdup_ps(pair)))
}

/// The [`LANES`] slots of `row` from `start` on as a vector, past its end the last slot
/// (the padding), every one clamped to it: [`super::group_at`] without the copy.
#[inline]
#[target_feature(enable = "avx2")]
fn indices(row: &[u32], start: usize, last: __m256i) -> __m256i {
    let remaining = row.len() - start;
    // SAFETY: a whole group is read within `row`; for a partial one the mask keeps the
    // load within it (masked-out lanes are not read).
    let idx = unsafe {
        let at = row.as_ptr().add(start).cast::<__m256i>();
        if remaining >= LANES {
            _mm256_loadu_si256(at)
        } else {
            let mask =
                _mm256_cmpgt_epi32(_mm256_set1_epi32(remaining as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
            _mm256_blendv_epi8(last, _mm256_maskload_epi32(at.cast::<i32>(), mask), mask)
        }
    };
    _mm256_min_epu32(idx, last)
}

/// (dx² + dy²) + dz², as the portable build adds it.
#[inline]
#[target_feature(enable = "avx2")]
fn norm2(dx: __m256, dy: __m256, dz: __m256) -> __m256 {
    _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz))
}

/// [`super::kernel_sums_chunk`]: the neighbours' coordinates gathered eight at a time.
#[target_feature(enable = "avx2")]
pub(super) fn kernel_sums_chunk(
    first: usize,
    out: &mut [f32],
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
) {
    let n = lanes.x.len();
    assert!(lanes.y.len() == n && lanes.z.len() == n && first + out.len() < n);
    let c = Constants::new(kernels);
    let pad = (n - 1) as u32;
    let last = _mm256_set1_epi32(pad as i32);
    let (x, y, z) = (lanes.x.as_ptr(), lanes.y.as_ptr(), lanes.z.as_ptr());
    for (i, sum) in (first..).zip(out.iter_mut()) {
        let (xi, yi, zi) = (_mm256_set1_ps(lanes.x[i]), _mm256_set1_ps(lanes.y[i]), _mm256_set1_ps(lanes.z[i]));
        let mut acc = c.zero;
        let row = lists.of(i);
        for start in (0..row.len()).step_by(LANES) {
            let idx = indices(row, start, last);
            // SAFETY: the indices are clamped to the last slot, so every gathered element
            // lies within the n-element arrays.
            let (xj, yj, zj) = unsafe {
                (_mm256_i32gather_ps::<4>(x, idx), _mm256_i32gather_ps::<4>(y, idx), _mm256_i32gather_ps::<4>(z, idx))
            };
            let (dx, dy, dz) = (_mm256_sub_ps(xi, xj), _mm256_sub_ps(yi, yj), _mm256_sub_ps(zi, zj));
            acc = _mm256_add_ps(acc, c.w_at(_mm256_sqrt_ps(norm2(dx, dy, dz))));
        }
        *sum = total(acc);
    }
}

/// Eight records, one per row, to eight vectors, one per field.
#[inline]
#[target_feature(enable = "avx2")]
fn transpose(r: [__m256; 8]) -> [__m256; 8] {
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(s0, s4),
        _mm256_permute2f128_ps::<0x20>(s1, s5),
        _mm256_permute2f128_ps::<0x20>(s2, s6),
        _mm256_permute2f128_ps::<0x20>(s3, s7),
        _mm256_permute2f128_ps::<0x31>(s0, s4),
        _mm256_permute2f128_ps::<0x31>(s1, s5),
        _mm256_permute2f128_ps::<0x31>(s2, s6),
        _mm256_permute2f128_ps::<0x31>(s3, s7),
    ]
}

/// [`super::accelerations_chunk`]: eight neighbours' records loaded whole and transposed.
#[target_feature(enable = "avx2")]
pub(super) fn accelerations_chunk(
    first: usize,
    out: &mut [[f32; 3]],
    shepard: Shepard,
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    let motion = &lanes.motion[..];
    let n = motion.len();
    let c = Constants::new(kernels);
    let pad = (n - 1) as u32;
    let pressure_mass = _mm256_set1_ps(scales.pressure_mass);
    assert!(first + out.len() < n);
    for (((i, acc), &near), sums) in (first..).zip(out.iter_mut()).zip(shepard.near).zip(shepard.sums.iter_mut()) {
        let m = motion[i].0;
        let (xi, yi, zi, own) =
            (_mm256_set1_ps(m[0]), _mm256_set1_ps(m[1]), _mm256_set1_ps(m[2]), _mm256_set1_ps(m[3]));
        let (vxi, vyi, vzi) = (_mm256_set1_ps(m[4]), _mm256_set1_ps(m[5]), _mm256_set1_ps(m[6]));
        let drag_i = _mm256_set1_ps(scales.drag_mass * m[7]);
        let (mut ax, mut ay, mut az) = (c.zero, c.zero, c.zero);
        let (mut w_sum, mut wp_sum) = (c.zero, c.zero);
        let row = lists.of(i);
        for start in (0..row.len()).step_by(LANES) {
            let base = motion.as_ptr();
            let record = |l: usize| {
                let j = row.get(start + l).map_or(pad as usize, |&j| (j as usize).min(n - 1));
                // SAFETY: j is at most the last of the n aligned records.
                unsafe { _mm256_load_ps(base.add(j).cast::<f32>()) }
            };
            let records = [record(0), record(1), record(2), record(3), record(4), record(5), record(6), record(7)];
            let [xj, yj, zj, pt_j, vxj, vyj, vzj, inv_rho_j] = transpose(records);
            let (dx, dy, dz) = (_mm256_sub_ps(xi, xj), _mm256_sub_ps(yi, yj), _mm256_sub_ps(zi, zj));
            let r2 = norm2(dx, dy, dz);
            let r = _mm256_sqrt_ps(r2);
            let fp = _mm256_mul_ps(_mm256_mul_ps(pressure_mass, _mm256_add_ps(own, pt_j)), c.grad_over_r(r));
            let apart = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(r2, c.zero), c.one);
            let fv = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(apart, drag_i), inv_rho_j), c.visc_laplacian(r));
            let term = |d: __m256, vj: __m256, vi: __m256| {
                _mm256_add_ps(_mm256_mul_ps(fp, d), _mm256_mul_ps(fv, _mm256_sub_ps(vj, vi)))
            };
            ax = _mm256_add_ps(ax, term(dx, vxj, vxi));
            ay = _mm256_add_ps(ay, term(dy, vyj, vyi));
            az = _mm256_add_ps(az, term(dz, vzj, vzi));
            if near {
                let w = c.w_at(r);
                let p_j = _mm256_div_ps(pt_j, _mm256_mul_ps(inv_rho_j, inv_rho_j));
                w_sum = _mm256_add_ps(w_sum, w);
                wp_sum = _mm256_add_ps(wp_sum, _mm256_mul_ps(w, p_j));
            }
        }
        *acc = [total(ax), total(ay), total(az)];
        if near {
            *sums = [total(w_sum), total(wp_sum)];
        }
    }
}
