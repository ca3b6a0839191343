//! Every root of a continuous scalar function on an interval: a grid scan for sign changes,
//! each refined by bisection to the last bit. Used by the steady-state solver only.

/// Roots of `f` on `[lo, hi]` found as sign changes between `n + 1` grid points, ascending.
/// Double roots that touch zero without crossing it are found only if a grid point hits them.
/// The solver scans with [`sampled_roots`]; this is its reference in the tests.
#[cfg(test)]
pub fn all_roots(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let samples: Vec<f64> = (0..=n).map(|i| f(grid_point(lo, hi, n, i))).collect();
    sampled_roots(&samples, f, lo, hi)
}

/// Point `i` of the grid of `n + 1` points from `lo` to `hi`.
pub fn grid_point(lo: f64, hi: f64, n: usize, i: usize) -> f64 {
    lo + (hi - lo) * i as f64 / n as f64
}

/// The roots of `f` a scan of `samples` finds: `samples[i]` is `f` at [`grid_point`]`(lo, hi,
/// samples.len() - 1, i)`, computed however is fastest. Only the samples' signs choose the
/// brackets, and the bisection evaluates `f` itself.
pub fn sampled_roots(samples: &[f64], f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> Vec<f64> {
    let n = samples.len() - 1;
    let x = |i: usize| grid_point(lo, hi, n, i);
    let mut roots = Vec::new();
    for (i, pair) in samples.windows(2).enumerate() {
        let [f0, f1] = [pair[0], pair[1]];
        if f0 == 0.0 {
            roots.push(x(i));
        } else if f0.is_finite() && f1.is_finite() && f0 * f1 < 0.0 {
            roots.push(bisect(&f, x(i), f0, x(i + 1)));
        }
    }
    if samples[n] == 0.0 {
        roots.push(x(n));
    }
    roots
}

/// Bisection on a bracket [a, b] with f(a) = fa of the opposite sign to f(b).
fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut fa: f64, mut b: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if mid <= a || mid >= b {
            break;
        }
        let fm = f(mid);
        if fm == 0.0 {
            return mid;
        }
        if (fm < 0.0) == (fa < 0.0) {
            (a, fa) = (mid, fm);
        } else {
            b = mid;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_simple_root() {
        let roots = all_roots(|x| (x - 0.3) * (x + 0.7) * (x - 2.0), -1.0, 3.0, 1000);
        assert_eq!(roots.len(), 3);
        for (r, want) in roots.iter().zip([-0.7, 0.3, 2.0]) {
            assert!((r - want).abs() < 1e-14, "{r} vs {want}");
        }
        assert!(all_roots(|x| x * x + 1.0, -1.0, 1.0, 100).is_empty());
    }
}
