//! Differentiable rasterisation of triangles and soft IoU (the paper's relationship
//! losses compare a ground-truth triplet's triangle with the same triplet rebuilt
//! from the denoised layout by the IoU of their renders).
//!
//! SoftRas coverage of a pixel centre `p`: `sigmoid(δ · d²(p, ∂T) / σ)`, `δ = +1`
//! inside `T`, −1 outside, `d` the distance to the triangle's boundary. Triangles are
//! in metres on a `res × res` grid over `[−extent, extent]²`; `σ` is given in
//! normalised device units (the grid spans [−1, 1]) as in SoftRas, so `σ = 1e-4` is
//! the usual sharpness at any extent. Soft IoU = `Σ P·T / Σ (P + T − P·T)`.

use tch::{Device, Kind, Tensor};

/// Pixel centres of a `res × res` grid over `[−extent, extent]²`, shape `[res², 2]`.
pub fn grid(res: i64, extent: f64, kind: Kind, device: Device) -> Tensor {
    let step = 2.0 * extent / res as f64;
    let axis = Tensor::arange(res, (kind, device)) * step + (-extent + step * 0.5);
    let gy = axis.view([res, 1]).expand([res, res], false);
    let gx = axis.view([1, res]).expand([res, res], false);
    Tensor::stack(&[gx.reshape([-1]), gy.reshape([-1])], 1)
}

/// Soft coverage of triangles `[N, 3, 2]` at grid points `[P, 2]`: `[N, P]`.
pub fn soft_coverage(tri: &Tensor, grid: &Tensor, sigma_ndc: f64, extent: f64) -> Tensor {
    let p = grid.unsqueeze(0); // [1, P, 2]
    let mut d2_min: Option<Tensor> = None;
    let mut signs: Vec<Tensor> = Vec::with_capacity(3);
    for k in 0..3 {
        let a = tri.select(1, k).unsqueeze(1); // [N, 1, 2]
        let b = tri.select(1, (k + 1) % 3).unsqueeze(1);
        let ab = &b - &a;
        let ap = &p - &a; // [N, P, 2]
        let len2 = (&ab * &ab).sum_dim_intlist(-1, false, tri.kind()).clamp_min(1e-12); // [N, 1]
        let t = ((&ap * &ab).sum_dim_intlist(-1, false, tri.kind()) / &len2).clamp(0.0, 1.0); // [N, P]
        let q = &a + &ab * t.unsqueeze(-1);
        let d = &p - q;
        let d2 = (&d * &d).sum_dim_intlist(-1, false, tri.kind());
        d2_min = Some(match d2_min {
            None => d2,
            Some(m) => m.minimum(&d2),
        });
        // z of (b − a) × (p − a).
        let cross = ab.select(-1, 0) * ap.select(-1, 1) - ab.select(-1, 1) * ap.select(-1, 0);
        signs.push(cross.sign());
    }
    let d2 = d2_min.unwrap_or_else(|| Tensor::zeros([0], (tri.kind(), tri.device())));
    // Inside when all three edge tests agree (either winding).
    let s = &signs[0] + &signs[1] + &signs[2];
    let inside = s.abs().ge(2.5);
    let delta = inside.to_kind(tri.kind()) * 2.0 - 1.0;
    let sigma = sigma_ndc * extent * extent;
    (delta * d2 / sigma).sigmoid()
}

/// Soft IoU of two coverage maps `[N, P]`: `[N]`.
pub fn soft_iou(p: &Tensor, t: &Tensor) -> Tensor {
    let inter = (p * t).sum_dim_intlist(-1, false, p.kind());
    let union = (p + t - p * t).sum_dim_intlist(-1, false, p.kind()).clamp_min(1e-9);
    inter / union
}

/// Triangles `[N, 3, 2]` moved so their centroid is at the origin.
pub fn centered(tri: &Tensor) -> Tensor {
    tri - tri.mean_dim(1, true, tri.kind())
}

/// Options of [`iou_loss`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RasterOptions {
    /// Grid resolution (the paper renders 128²).
    pub res: i64,
    /// Half-size of the rendered square, metres.
    pub extent: f64,
    /// SoftRas sharpness in normalised device units.
    pub sigma_ndc: f64,
    /// Centre both triangles before comparing (the paper: O2O and C2C yes, O2R no).
    pub align_translation: bool,
}

/// `1 − mean soft IoU` over the valid triangles (`valid`: `[N]` 0/1), `pred` and
/// `gt` `[N, 3, 2]` in metres. No valid triangle gives 0 (and no gradient).
pub fn iou_loss(pred: &Tensor, gt: &Tensor, valid: &Tensor, o: &RasterOptions) -> Tensor {
    let (p, g) =
        if o.align_translation { (centered(pred), centered(gt)) } else { (pred.shallow_clone(), gt.shallow_clone()) };
    let iou: Tensor = 1.0 - soft_iou_loss(&p, &g, o.res, o.extent, o.sigma_ndc);
    let v = valid.to_kind(pred.kind());
    let n = v.sum(pred.kind()).clamp_min(1.0);
    (v.sum(pred.kind()) - (iou * &v).sum(pred.kind())) / n
}

/// Per triangle `1 − soft IoU` of the renders of `pred` and `gt` (`[N, 3, 2]`,
/// metres, as placed) on a `res²` grid over `[−extent, extent]²`: `[N]`.
pub fn soft_iou_loss(pred: &Tensor, gt: &Tensor, res: i64, extent: f64, sigma_ndc: f64) -> Tensor {
    let grid = grid(res, extent, pred.kind(), pred.device());
    1.0 - soft_iou(&soft_coverage(pred, &grid, sigma_ndc, extent), &soft_coverage(gt, &grid, sigma_ndc, extent))
}

/// Per triangle mean squared difference of the soft renders (the ablation's
/// "rasterised MSE"): `[N]`.
pub fn soft_mse(pred: &Tensor, gt: &Tensor, res: i64, extent: f64, sigma_ndc: f64) -> Tensor {
    let grid = grid(res, extent, pred.kind(), pred.device());
    (soft_coverage(pred, &grid, sigma_ndc, extent) - soft_coverage(gt, &grid, sigma_ndc, extent)).square().mean_dim(
        -1,
        false,
        pred.kind(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(v: &[f64]) -> Tensor {
        Tensor::from_slice(v).view([-1, 3, 2])
    }

    #[test]
    fn coverage_is_the_triangle() {
        // Right triangle of legs 1 m: area 0.5 m² of the 4 m² grid.
        let g = grid(64, 1.0, Kind::Double, Device::Cpu);
        for t in [tri(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]), tri(&[0.0, 0.0, 0.0, 1.0, 1.0, 0.0])] {
            let c = soft_coverage(&t, &g, 1e-5, 1.0);
            let area = c.sum(Kind::Double).double_value(&[]) * (2.0f64 / 64.0).powi(2);
            assert!((area - 0.5).abs() < 0.03, "{area}");
        }
        let a = tri(&[-0.5, -0.5, 0.5, -0.5, 0.0, 0.5]);
        let c = soft_coverage(&a, &g, 1e-5, 1.0);
        // A soft map against itself: 1 up to its blurred edge pixels.
        assert!(soft_iou(&c, &c).double_value(&[0]) > 0.97);
        let far = tri(&[5.0, 5.0, 6.0, 5.0, 5.0, 6.0]);
        assert!(soft_iou(&c, &soft_coverage(&far, &g, 1e-5, 1.0)).double_value(&[0]) < 1e-6);
        // A translated copy: low IoU without alignment, 1 with it.
        let moved = &a + 0.4;
        let o = RasterOptions { res: 64, extent: 1.0, sigma_ndc: 1e-5, align_translation: false };
        let valid = Tensor::from_slice(&[1.0f64]);
        assert!(iou_loss(&moved, &a, &valid, &o).double_value(&[]) > 0.5);
        let o = RasterOptions { align_translation: true, ..o };
        let aligned = iou_loss(&moved, &a, &valid, &o).double_value(&[]);
        assert!(aligned < 0.06, "{aligned}");
        assert!((aligned - iou_loss(&a, &a, &valid, &o).double_value(&[])).abs() < 1e-9);
        // Invalid triangles do not count.
        let both = Tensor::cat(&[&a, &far], 0);
        let v = Tensor::from_slice(&[1.0f64, 0.0]);
        let o = RasterOptions { align_translation: false, ..o };
        let one = iou_loss(&a, &a, &valid, &o).double_value(&[]);
        assert!((iou_loss(&both, &Tensor::cat(&[&a, &a], 0), &v, &o).double_value(&[]) - one).abs() < 1e-9);
        assert_eq!(iou_loss(&both, &both, &Tensor::zeros([2], (Kind::Double, Device::Cpu)), &o).double_value(&[]), 0.0);
    }

    #[test]
    fn gradients_match_finite_differences() {
        let o = RasterOptions { res: 24, extent: 1.0, sigma_ndc: 2e-3, align_translation: true };
        let gt = tri(&[-0.6, -0.4, 0.5, -0.5, 0.1, 0.6]);
        let base = [-0.5, -0.3, 0.6, -0.45, 0.0, 0.5];
        let pred = tri(&base).set_requires_grad(true);
        let valid = Tensor::from_slice(&[1.0f64]);
        let loss = iou_loss(&pred, &gt, &valid, &o);
        loss.backward();
        let grad: Vec<f64> = Vec::<f64>::try_from(pred.grad().reshape([-1])).expect("grad");
        let h = 1e-5;
        for k in 0..6 {
            let mut plus = base;
            plus[k] += h;
            let mut minus = base;
            minus[k] -= h;
            let f = |v: [f64; 6]| iou_loss(&tri(&v), &gt, &valid, &o).double_value(&[]);
            let fd = (f(plus) - f(minus)) / (2.0 * h);
            assert!(
                (fd - grad[k]).abs() <= 1e-4 + 1e-3 * fd.abs(),
                "coordinate {k}: autograd {} vs finite difference {fd}",
                grad[k]
            );
        }
        assert!(grad.iter().any(|g| g.abs() > 1e-3));
    }
}
