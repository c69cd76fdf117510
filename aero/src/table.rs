//! Linear interpolation in tables (chord against span station, motion against time).

/// Linear interpolation in a table (held constant outside; empty table gives 0).
pub(crate) fn interp(x: &[f64], y: &[f64], t: f64) -> f64 {
    let n = x.len().min(y.len());
    if n == 0 {
        return 0.0;
    }
    if t <= x[0] {
        return y[0];
    }
    if t >= x[n - 1] {
        return y[n - 1];
    }
    let k = x[..n].partition_point(|&v| v <= t).clamp(1, n - 1);
    let (x0, x1) = (x[k - 1], x[k]);
    y[k - 1] + (y[k] - y[k - 1]) * (t - x0) / (x1 - x0)
}
