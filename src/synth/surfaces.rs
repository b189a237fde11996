//! The standard shape-from-shading test surfaces of Zhang, Tsai, Cryer & Shah, "Shape from
//! shading: a survey" (IEEE TPAMI 21(8), 1999), with analytic depth and gradient, in pixels.
//! Gradients are in image axes: p along columns, q along rows (downward).

/// Depth z \[px\] and gradient (p, q) at a pixel centre.
pub type DepthSample = (f64, f64, f64);

/// A hemisphere of radius `radius` centred in a `width`×`height` image, on a flat background
/// at z = 0. The gradient at the rim is capped at `MAX_SLOPE`.
pub fn sphere(col: f64, row: f64, width: u32, height: u32, radius: f64) -> DepthSample {
    let (cx, cy) = ((f64::from(width) - 1.0) / 2.0, (f64::from(height) - 1.0) / 2.0);
    let (dx, dy) = (col - cx, row - cy);
    let r2 = radius * radius - dx * dx - dy * dy;
    if r2 <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let z = r2.sqrt();
    let cap = |g: f64| g.clamp(-MAX_SLOPE, MAX_SLOPE);
    (z, cap(-dx / z), cap(-dy / z))
}

/// Largest slope reported at silhouettes where the true gradient is infinite.
pub const MAX_SLOPE: f64 = 50.0;

/// The vase f(y) = 0.15 − 0.1·y(6y+1)²(y−1)²(3y−2).
fn vase_profile(y: f64) -> (f64, f64) {
    let a = 6.0 * y + 1.0;
    let b = y - 1.0;
    let c = 3.0 * y - 2.0;
    let f = 0.15 - 0.1 * y * a * a * b * b * c;
    // d/dy of y·a²·b²·c by the product rule.
    let d = a * a * b * b * c + y * 12.0 * a * b * b * c + y * a * a * 2.0 * b * c + y * a * a * b * b * 3.0;
    (f, -0.1 * d)
}

/// The vase Z(x, y) = sqrt(f(y)² − x²), x ∈ [−0.5, 0.5] across the columns and y ∈ [0, 1] down
/// the rows, scaled so that one unit is (width − 1) pixels; 0 outside the vase.
pub fn vase(col: f64, row: f64, width: u32, height: u32) -> DepthSample {
    let scale = f64::from(width) - 1.0;
    let x = col / scale - 0.5;
    let y = row / (f64::from(height) - 1.0);
    let (f, df) = vase_profile(y);
    let z2 = f * f - x * x;
    if z2 <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let z = z2.sqrt();
    let cap = |g: f64| g.clamp(-MAX_SLOPE, MAX_SLOPE);
    // Z_px = scale·Z; ∂Z_px/∂col = Z_x, ∂Z_px/∂row = Z_y · scale/(height − 1).
    let rows_per_unit = f64::from(height) - 1.0;
    (scale * z, cap(-x / z), cap(f * df / z * scale / rows_per_unit))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vase_profile_derivative_matches_finite_difference() {
        for y in [0.1, 0.37, 0.5, 0.81] {
            let e = 1e-6;
            let fd = (vase_profile(y + e).0 - vase_profile(y - e).0) / (2.0 * e);
            assert!((vase_profile(y).1 - fd).abs() < 1e-6, "y = {y}");
        }
    }

    #[test]
    fn gradients_match_finite_differences_inside() {
        let e = 1e-5;
        let (z, p, q) = sphere(70.0, 60.0, 128, 128, 52.0);
        assert!((z - (52.0f64.powi(2) - 6.5f64.powi(2) - 3.5f64.powi(2)).sqrt()).abs() < 1e-12);
        let fdp = (sphere(70.0 + e, 60.0, 128, 128, 52.0).0 - sphere(70.0 - e, 60.0, 128, 128, 52.0).0) / (2.0 * e);
        let fdq = (sphere(70.0, 60.0 + e, 128, 128, 52.0).0 - sphere(70.0, 60.0 - e, 128, 128, 52.0).0) / (2.0 * e);
        assert!((p - fdp).abs() < 1e-6 && (q - fdq).abs() < 1e-6);
        let (_, p, q) = vase(60.0, 40.0, 128, 128);
        let fdp = (vase(60.0 + e, 40.0, 128, 128).0 - vase(60.0 - e, 40.0, 128, 128).0) / (2.0 * e);
        let fdq = (vase(60.0, 40.0 + e, 128, 128).0 - vase(60.0, 40.0 - e, 128, 128).0) / (2.0 * e);
        assert!((p - fdp).abs() < 1e-5 && (q - fdq).abs() < 1e-5, "{p} {fdp} {q} {fdq}");
    }
}
