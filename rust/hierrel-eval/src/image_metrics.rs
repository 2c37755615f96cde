//! FID, KID and SCA from backbone features (`[N, D]` float64 tensors).
//!
//! * FID: `‖μ₁ − μ₂‖² + tr Σ₁ + tr Σ₂ − 2 tr √(Σ₁Σ₂)` with unbiased covariances
//!   (numpy `cov`), the trace of the square root from the eigenvalues of the
//!   symmetric `√Σ₁ Σ₂ √Σ₁` (equal to scipy's `sqrtm` route for PSD inputs).
//! * KID: the unbiased MMD² with the cubic polynomial kernel
//!   `k(x, y) = (xᵀy / d + 1)³` (Bińkowski et al.; clean-fid and torch-fidelity),
//!   averaged over random subsets; reports multiply by 1000.
//! * SCA: a linear classifier (logistic regression on standardised features, Adam,
//!   full batch) trained to tell reference from generated renders on a balanced
//!   80 % split and scored on the other 20 %, averaged over repeated random splits
//!   (ATISS fine-tunes AlexNet; ours is a linear probe on the named backbone's
//!   features). 0.5 is ideal.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use tch::{Device, Kind, Tensor};

fn mean_cov(f: &Tensor) -> (Tensor, Tensor) {
    let n = f.size()[0] as f64;
    let mu = f.mean_dim(0, false, Kind::Double);
    let c = f - &mu;
    let cov = c.transpose(0, 1).matmul(&c) / (n - 1.0).max(1.0);
    (mu, cov)
}

/// The Fréchet distance of two feature sets.
pub fn fid(a: &Tensor, b: &Tensor) -> f64 {
    let (a, b) = (a.to_kind(Kind::Double), b.to_kind(Kind::Double));
    let (m1, s1) = mean_cov(&a);
    let (m2, s2) = mean_cov(&b);
    let (l, v) = s1.linalg_eigh("L");
    let sqrt1 = (&v * l.clamp_min(0.0).sqrt().unsqueeze(0)).matmul(&v.transpose(0, 1));
    let m = sqrt1.matmul(&s2).matmul(&sqrt1);
    let m = (&m + m.transpose(0, 1)) * 0.5;
    let tr_sqrt = m.linalg_eigvalsh("L").clamp_min(0.0).sqrt().sum(Kind::Double).double_value(&[]);
    let d = (&m1 - &m2).square().sum(Kind::Double).double_value(&[]);
    d + s1.trace().double_value(&[]) + s2.trace().double_value(&[]) - 2.0 * tr_sqrt
}

/// Unbiased MMD² of one pair of equally sized samples with the cubic kernel.
pub fn mmd2_polynomial(x: &Tensor, y: &Tensor) -> f64 {
    let d = x.size()[1] as f64;
    let k = |a: &Tensor, b: &Tensor| (a.matmul(&b.transpose(0, 1)) / d + 1.0).pow_tensor_scalar(3);
    let (m, n) = (x.size()[0] as f64, y.size()[0] as f64);
    let (kxx, kyy, kxy) = (k(x, x), k(y, y), k(x, y));
    let off =
        |t: &Tensor| t.sum(Kind::Double).double_value(&[]) - t.diagonal(0, 0, 1).sum(Kind::Double).double_value(&[]);
    off(&kxx) / (m * (m - 1.0)) + off(&kyy) / (n * (n - 1.0)) - 2.0 * kxy.sum(Kind::Double).double_value(&[]) / (m * n)
}

/// KID: MMD² averaged over `subsets` random subsets of `subset_size` from each side
/// (capped at the smaller set), seeded.
pub fn kid(a: &Tensor, b: &Tensor, subsets: usize, subset_size: usize, seed: u64) -> f64 {
    let (a, b) = (a.to_kind(Kind::Double), b.to_kind(Kind::Double));
    let (na, nb) = (a.size()[0] as usize, b.size()[0] as usize);
    let m = subset_size.min(na).min(nb);
    if m < 2 {
        return f64::NAN;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let pick = |n: usize, rng: &mut rand_chacha::ChaCha8Rng| {
        let mut idx: Vec<i64> = (0..n as i64).collect();
        idx.shuffle(rng);
        idx.truncate(m);
        Tensor::from_slice(&idx)
    };
    let mut total = 0.0;
    for _ in 0..subsets.max(1) {
        let (ia, ib) = (pick(na, &mut rng), pick(nb, &mut rng));
        total += mmd2_polynomial(&a.index_select(0, &ia), &b.index_select(0, &ib));
    }
    total / subsets.max(1) as f64
}

/// SCA: mean test accuracy over `runs` random balanced splits.
pub fn sca(reference: &Tensor, generated: &Tensor, runs: usize, seed: u64) -> f64 {
    let n = reference.size()[0].min(generated.size()[0]) as usize;
    if n < 5 {
        return f64::NAN;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut acc = 0.0;
    for run in 0..runs.max(1) {
        let mut ir: Vec<i64> = (0..reference.size()[0]).collect();
        let mut ig: Vec<i64> = (0..generated.size()[0]).collect();
        ir.shuffle(&mut rng);
        ig.shuffle(&mut rng);
        let n_train = (n * 4 / 5).max(1);
        let sel = |f: &Tensor, idx: &[i64]| f.index_select(0, &Tensor::from_slice(idx)).to_kind(Kind::Float);
        let xtr = Tensor::cat(&[sel(reference, &ir[..n_train]), sel(generated, &ig[..n_train])], 0);
        let xte = Tensor::cat(&[sel(reference, &ir[n_train..n]), sel(generated, &ig[n_train..n])], 0);
        let n_te = (n - n_train) as i64;
        let ytr = Tensor::cat(
            &[
                Tensor::ones([n_train as i64], (Kind::Float, Device::Cpu)),
                Tensor::zeros([n_train as i64], (Kind::Float, Device::Cpu)),
            ],
            0,
        );
        let yte = Tensor::cat(
            &[Tensor::ones([n_te], (Kind::Float, Device::Cpu)), Tensor::zeros([n_te], (Kind::Float, Device::Cpu))],
            0,
        );
        let mu = xtr.mean_dim(0, true, Kind::Float);
        let sd = xtr.std_dim(0, true, true).clamp_min(1e-6);
        let (xtr, xte) = ((&xtr - &mu) / &sd, (&xte - &mu) / &sd);
        tch::manual_seed((seed + run as u64) as i64);
        let d = xtr.size()[1];
        let w = (Tensor::randn([d], (Kind::Float, Device::Cpu)) * 0.01).set_requires_grad(true);
        let b = Tensor::zeros([1], (Kind::Float, Device::Cpu)).set_requires_grad(true);
        let mut opt_state = [(w.zeros_like(), w.zeros_like()), (b.zeros_like(), b.zeros_like())];
        for step in 1..=300 {
            let logits = xtr.matmul(&w) + &b;
            let loss = logits.binary_cross_entropy_with_logits::<Tensor>(&ytr, None, None, tch::Reduction::Mean)
                + w.square().sum(Kind::Float) * 1e-3;
            loss.backward();
            tch::no_grad(|| {
                for (p, (m, v)) in [&w, &b].into_iter().zip(opt_state.iter_mut()) {
                    let g = p.grad();
                    *m = &*m * 0.9 + &g * 0.1;
                    *v = &*v * 0.999 + g.square() * 0.001;
                    let mh = &*m / (1.0 - 0.9f64.powi(step));
                    let vh = &*v / (1.0 - 0.999f64.powi(step));
                    let mut p = p.shallow_clone();
                    let _ = p.g_sub_(&(mh / (vh.sqrt() + 1e-8) * 1e-2));
                    let _ = p.grad().zero_();
                }
            });
        }
        let pred = tch::no_grad(|| (xte.matmul(&w) + &b).gt(0.0).to_kind(Kind::Float));
        acc += pred.eq_tensor(&yte).to_kind(Kind::Double).mean(Kind::Double).double_value(&[]);
    }
    acc / runs.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feats(n: i64, d: i64, phase: f64) -> Tensor {
        let v: Vec<f64> = (0..n * d)
            .map(|k| {
                let (i, j) = ((k / d) as f64, (k % d) as f64);
                (i * 0.37 + j * 1.3 + phase).sin() + 0.1 * (i * j * 0.01 + phase).cos()
            })
            .collect();
        Tensor::from_slice(&v).view([n, d])
    }

    /// Expected values computed with numpy and `scipy.linalg.sqrtm` (the snippet is
    /// in docs/evaluation.md, "Reference values").
    #[test]
    fn fid_and_kid_match_numpy() {
        let (a, b) = (feats(40, 6, 0.0), feats(50, 6, 0.7));
        let f = fid(&a, &b);
        assert!((f - FID_REF).abs() < 1e-6 * FID_REF.abs().max(1.0), "{f} vs {FID_REF}");
        assert!(fid(&a, &a).abs() < 1e-6);
        let m = mmd2_polynomial(&a, &b);
        assert!((m - MMD_REF).abs() < 1e-9, "{m} vs {MMD_REF}");
        // One subset of everything is the plain unbiased estimate.
        assert!((kid(&a.narrow(0, 0, 40), &b.narrow(0, 0, 40), 1, 40, 0) - MMD40_REF).abs() < 1e-9);
    }

    #[test]
    fn sca_separates_different_sets_and_not_equal_ones() {
        tch::manual_seed(0);
        let a = Tensor::randn([200, 8], (Kind::Double, Device::Cpu));
        let b = Tensor::randn([200, 8], (Kind::Double, Device::Cpu));
        let same = sca(&a, &b, 5, 1);
        assert!((same - 0.5).abs() < 0.12, "{same}");
        let shifted = &b + 1.5;
        let apart = sca(&a, &shifted, 5, 1);
        assert!(apart > 0.9, "{apart}");
    }

    const FID_REF: f64 = 0.0893945922601409;
    const MMD_REF: f64 = -0.04456465240446761;
    const MMD40_REF: f64 = -0.08736708375983948;
}
