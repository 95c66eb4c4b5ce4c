//! Levenberg-Marquardt over a handful of parameters with a forward-difference Jacobian: the
//! refinements here have at most a few dozen unknowns and residuals cheap to evaluate, so
//! exactness of the Jacobian matters less than keeping each model's code readable.

use nalgebra::{DMatrix, DVector};

/// The minimiser of `sum r(p)^2` from `start`, and `J^T J` there (for covariances).
pub fn levenberg_marquardt(
    start: DVector<f64>,
    residual: impl Fn(&DVector<f64>) -> DVector<f64>,
    iterations: usize,
) -> (DVector<f64>, DMatrix<f64>) {
    let n = start.len();
    let mut p = start;
    let mut r = residual(&p);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let jacobian = |p: &DVector<f64>, r: &DVector<f64>| {
        let mut j = DMatrix::zeros(r.len(), n);
        for k in 0..n {
            let h = 1e-6 * p[k].abs().max(1.0);
            let mut q = p.clone();
            q[k] += h;
            j.set_column(k, &((residual(&q) - r) / h));
        }
        j
    };
    let mut j = jacobian(&p, &r);
    for _ in 0..iterations {
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let q = &p + &step;
            let rq = residual(&q);
            let cq = rq.norm_squared();
            if cq < cost {
                let done = (cost - cq) < 1e-12 * cost.max(1e-30) || step.norm() < 1e-12;
                p = q;
                r = rq;
                cost = cq;
                lambda = (lambda * 0.3).max(1e-9);
                improved = !done;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
        j = jacobian(&p, &r);
    }
    let jtj = j.transpose() * &j;
    (p, jtj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential() {
        let t: Vec<f64> = (0..30).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.5 * (-1.3 * t).exp() + 0.4).collect();
        let (p, _) = levenberg_marquardt(
            DVector::from_vec(vec![1.0, -0.5, 0.0]),
            |p| DVector::from_iterator(t.len(), t.iter().zip(&y).map(|(t, y)| p[0] * (p[1] * t).exp() + p[2] - y)),
            100,
        );
        assert!((p[0] - 2.5).abs() < 1e-6 && (p[1] + 1.3).abs() < 1e-6 && (p[2] - 0.4).abs() < 1e-6, "{p}");
    }
}
