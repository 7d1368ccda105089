//! Statistics for sampling tests: Pearson's chi-square with pooling of sparse cells, and
//! its critical values.

/// The standard normal quantile of 0.99 (the critical value at alpha = 0.01).
pub const Z_99: f64 = 2.326_348;

/// The (1 - alpha) quantile of chi-square with `dof` degrees of freedom by the Wilson-Hilferty
/// cube-root normal approximation (accurate to about 0.1% for dof > 30); z is the standard
/// normal quantile of 1 - alpha.
pub fn chi_square_quantile(dof: f64, z: f64) -> f64 {
    let h = 2.0 / (9.0 * dof);
    dof * (1.0 - h + z * h.sqrt()).powi(3)
}

/// Pearson's statistic of `observed` against `expected` counts, with cells whose expected
/// count is below 5 pooled together (in order) until each pool reaches 5, as the chi-square
/// approximation needs. Returns (statistic, degrees of freedom), or an error naming a cell
/// that received samples where none can fall.
pub fn pooled_chi_square(observed: &[u64], expected: &[f64]) -> Result<(f64, usize), String> {
    assert_eq!(observed.len(), expected.len());
    let mut statistic = 0.0;
    let mut cells = 0usize;
    let (mut pool_observed, mut pool_expected) = (0.0, 0.0);
    for (i, (&o, &e)) in observed.iter().zip(expected).enumerate() {
        if e <= 0.0 && o > 0 {
            return Err(format!("cell {i} has {o} samples where the pdf is 0"));
        }
        if e >= 5.0 {
            statistic += (o as f64 - e).powi(2) / e;
            cells += 1;
            continue;
        }
        pool_observed += o as f64;
        pool_expected += e;
        if pool_expected >= 5.0 {
            statistic += (pool_observed - pool_expected).powi(2) / pool_expected;
            cells += 1;
            (pool_observed, pool_expected) = (0.0, 0.0);
        }
    }
    if pool_expected > 0.0 {
        statistic += (pool_observed - pool_expected).powi(2) / pool_expected;
        cells += 1;
    }
    Ok((statistic, cells.saturating_sub(1)))
}
