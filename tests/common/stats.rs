//! Statistics for the sampling tests (BSDF lobes, the environment map, the Sobol sampler):
//! Pearson's chi-square goodness-of-fit test with its exact p-value: the regularized upper
//! incomplete gamma function Q(a, x) (series and continued fraction, as in Press et al.,
//! "Numerical Recipes", 3rd ed., section 6.2) with ln Gamma by the Lanczos approximation
//! (g = 7, 9 terms).

/// ln Gamma(x) for x > 0.
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// The regularized upper incomplete gamma function Q(a, x) = Gamma(a, x) / Gamma(a).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    assert!(a > 0.0 && x >= 0.0, "gamma_q({a}, {x})");
    if x == 0.0 {
        return 1.0;
    }
    let log_prefactor = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // P(a, x) = e^-x x^a / Gamma(a + 1) sum_n x^n / ((a + 1) ... (a + n)).
        let mut term = 1.0 / a;
        let mut sum = term;
        for n in 1..10_000 {
            term *= x / (a + n as f64);
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        1.0 - sum * log_prefactor.exp()
    } else {
        // Q(a, x) = e^-x x^a / Gamma(a) * 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - ...)),
        // evaluated by the modified Lentz method.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let step = d * c;
            h *= step;
            if (step - 1.0).abs() < 1e-16 {
                break;
            }
        }
        log_prefactor.exp() * h
    }
}

/// Upper tail probability of the chi-square distribution with `dof` degrees of freedom.
pub fn chi_square_p_value(statistic: f64, dof: usize) -> f64 {
    gamma_q(0.5 * dof as f64, 0.5 * statistic)
}

/// The per-test significance level that keeps the chance of any false rejection among
/// `tests` independent tests at `alpha` (Sidak correction).
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}

/// The outcome of a chi-square test.
#[derive(Clone, Copy, Debug)]
pub struct ChiSquare {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Cells pooled because their expected counts were below MIN_EXPECTED.
    pub pooled: usize,
}

/// Cells expected to receive fewer samples than this are pooled (the usual rule of thumb
/// under which the statistic follows the chi-square distribution).
pub const MIN_EXPECTED: f64 = 5.0;

/// How cells expected to get fewer than MIN_EXPECTED samples are pooled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pooling {
    /// All into one bin, which joins the smallest other bin if it still falls short: for
    /// histograms whose sparse cells lie scattered (a lobe's tails, its lost samples).
    OneBin,
    /// With their neighbours in order, each pool closed once it reaches MIN_EXPECTED: for
    /// maps whose sparse cells are contiguous (rows near a pole), so that an error confined
    /// to them still shows. A sample in a cell where none can fall (expected 0) fails the
    /// test outright.
    Neighbours,
}

/// Pearson's test of observed counts against expected ones (same total), with sparse cells
/// pooled into one bin ([`Pooling::OneBin`]).
pub fn chi_square(observed: &[u64], expected: &[f64]) -> ChiSquare {
    chi_square_pooled(observed, expected, Pooling::OneBin)
}

/// Pearson's test of observed counts against expected ones (same total), with sparse cells
/// pooled as `pooling` says.
pub fn chi_square_pooled(observed: &[u64], expected: &[f64], pooling: Pooling) -> ChiSquare {
    assert_eq!(observed.len(), expected.len());
    let impossible = observed
        .iter()
        .zip(expected)
        .any(|(&o, &e)| o > 0 && e <= 0.0);
    if pooling == Pooling::Neighbours && impossible {
        return ChiSquare {
            statistic: f64::INFINITY,
            dof: observed.len().saturating_sub(1).max(1),
            p_value: 0.0,
            pooled: 0,
        };
    }
    let mut bins: Vec<(f64, f64)> = Vec::new();
    let (mut pool_o, mut pool_e, mut pooled) = (0.0, 0.0, 0);
    for (o, e) in observed.iter().zip(expected) {
        if *e >= MIN_EXPECTED {
            bins.push((*o as f64, *e));
            continue;
        }
        pool_o += *o as f64;
        pool_e += e.max(0.0);
        pooled += 1;
        if pooling == Pooling::Neighbours && pool_e >= MIN_EXPECTED {
            bins.push((pool_o, pool_e));
            (pool_o, pool_e) = (0.0, 0.0);
        }
    }
    if pool_e > 0.0 || pool_o > 0.0 {
        if pool_e >= MIN_EXPECTED || bins.is_empty() || pooling == Pooling::Neighbours {
            bins.push((pool_o, pool_e));
        } else {
            let smallest = (0..bins.len())
                .min_by(|a, b| bins[*a].1.total_cmp(&bins[*b].1))
                .unwrap();
            bins[smallest].0 += pool_o;
            bins[smallest].1 += pool_e;
        }
    }
    let statistic: f64 = bins
        .iter()
        .map(|(o, e)| {
            if *e > 0.0 {
                (o - e) * (o - e) / e
            } else if *o > 0.0 {
                f64::INFINITY
            } else {
                0.0
            }
        })
        .sum();
    let dof = bins.len().saturating_sub(1).max(1);
    let p_value = if statistic.is_finite() {
        chi_square_p_value(statistic, dof)
    } else {
        0.0
    };
    ChiSquare {
        statistic,
        dof,
        p_value,
        pooled,
    }
}

#[test]
fn incomplete_gamma_matches_closed_forms() {
    // Q(1, x) = e^-x and Q(n + 1, x) = e^-x sum_{k<=n} x^k / k!; tabulated chi-square
    // quantiles (dof 1, 10, 100, 1000).
    for x in [0.01, 0.5, 1.0, 2.0, 7.5, 30.0] {
        let q1 = gamma_q(1.0, x);
        assert!((q1 - (-x).exp()).abs() < 1e-13, "Q(1, {x}) = {q1}");
        let q4 = gamma_q(4.0, x);
        let exact = (-x).exp() * (1.0 + x + x * x / 2.0 + x * x * x / 6.0);
        assert!(
            (q4 - exact).abs() < 1e-13,
            "Q(4, {x}) = {q4}, expected {exact}"
        );
    }
    for (statistic, dof, p) in [
        (3.841_458_820_694_124, 1, 0.05),
        (6.634_896_601_021_214, 1, 0.01),
        (18.307_038_053_275_146, 10, 0.05),
        (124.342_113_404_969_03, 100, 0.05),
        (1_106.968_994_352_217_4, 1000, 0.01),
    ] {
        let got = chi_square_p_value(statistic, dof);
        assert!(
            ((got - p) / p).abs() < 1e-6,
            "chi2({statistic}, {dof}): {got}, not {p}"
        );
    }
    // Large and small shapes, from mpmath (30 digits).
    for (a, x, q) in [
        (250.0, 240.0, 0.732_349_930_145_984),
        (0.5, 0.01, 0.887_537_083_981_715),
        (30.5, 45.0, 0.009_260_595_110_465_184),
    ] {
        let got = gamma_q(a, x);
        assert!(
            ((got - q) / q).abs() < 1e-10,
            "Q({a}, {x}) = {got}, not {q}"
        );
    }
    assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
}

#[test]
fn pooling_keeps_every_bin_above_the_minimum() {
    let observed = [100, 98, 3, 1, 2, 0];
    let expected = [99.0, 99.0, 2.0, 1.5, 1.0, 0.5];
    let r = chi_square(&observed, &expected);
    assert_eq!(r.pooled, 4);
    // Pooled: observed 6, expected 5: three bins, two dof.
    assert_eq!(r.dof, 2);
    let statistic = 1.0 / 99.0 + 1.0 / 99.0 + 1.0 / 5.0;
    assert!((r.statistic - statistic).abs() < 1e-12);
    // A pool short of the minimum joins the smallest bin.
    let r = chi_square(&[50, 60, 1], &[55.0, 55.0, 1.0]);
    assert_eq!((r.pooled, r.dof), (1, 1));
    // Pooled with neighbours: [2, 1.5, 1.5] reaches 5 and closes; the 0 cell is left alone.
    let r = chi_square_pooled(
        &[100, 98, 3, 1, 2, 0],
        &[99.0, 99.0, 2.0, 1.5, 1.5, 0.0],
        Pooling::Neighbours,
    );
    assert_eq!((r.pooled, r.dof), (4, 2));
    // There, a sample where the pdf is 0 fails, even inside a pool that would absorb it.
    let r = chi_square_pooled(
        &[100, 98, 3, 1, 2, 1],
        &[99.0, 99.0, 2.0, 1.5, 1.5, 0.0],
        Pooling::Neighbours,
    );
    assert_eq!(r.p_value, 0.0);
    assert!(r.statistic.is_infinite());
}
