//! The few statistical functions population studies need: the standard normal's CDF and
//! quantile (for sampling a truncated normal by inversion) and the Wilson score interval of
//! a pass rate.

/// The standard normal CDF Φ(x) = erfc(−x/√2)/2 (libm's erfc, accurate to about 1 ulp), so
/// that far tails keep their relative precision.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile Φ⁻¹(p) for p in (0, 1), by Wichura's algorithm AS 241
/// (PPND16; Applied Statistics 37(3), 477–484, 1988): rational approximations accurate to
/// about 1 part in 10¹⁶. ±∞ at 0 and 1, NaN outside [0, 1].
// The coefficients as Wichura printed them, digit for digit (some past f64's precision).
#[allow(clippy::excessive_precision, clippy::inconsistent_digit_grouping)]
pub fn normal_quantile(p: f64) -> f64 {
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q
            * (((((((2509.0809287301227 * r + 33430.575583588128) * r + 67265.770927008700)
                * r
                + 45921.953931549871)
                * r
                + 13731.693765509461)
                * r
                + 1971.5909503065513)
                * r
                + 133.14166789178438)
                * r
                + 3.3871328727963665)
            / (((((((5226.4952788525454 * r + 28729.085735721942) * r + 39307.895800092710)
                * r
                + 21213.794301586595)
                * r
                + 5394.1960214247511)
                * r
                + 687.18700749205791)
                * r
                + 42.313330701600911)
                * r
                + 1.0);
    }
    let r0 = if q < 0.0 { p } else { 1.0 - p };
    let r = (-r0.ln()).sqrt();
    let x = if r <= 5.0 {
        let r = r - 1.6;
        (((((((7.7454501427834141e-4 * r + 0.022723844989269184) * r + 0.24178072517745061) * r
            + 1.2704582524523684)
            * r
            + 3.6478483247632045)
            * r
            + 5.7694972214606914)
            * r
            + 4.6303378461565453)
            * r
            + 1.4234371107496835)
            / (((((((1.0507500716444169e-9 * r + 5.4759380849953449e-4) * r
                + 0.015198666563616457)
                * r
                + 0.14810397642748007)
                * r
                + 0.68976733498510005)
                * r
                + 1.6763848301838038)
                * r
                + 2.0531916266377588)
                * r
                + 1.0)
    } else {
        let r = r - 5.0;
        (((((((2.0103343992922881e-7 * r + 2.7115555687434876e-5) * r + 1.2426609473880784e-3)
            * r
            + 0.026532189526576123)
            * r
            + 0.29656057182850489)
            * r
            + 1.7848265399172913)
            * r
            + 5.4637849111641144)
            * r
            + 6.6579046435011033)
            / (((((((2.0442631033899397e-15 * r + 1.4215117583164459e-7) * r
                + 1.8463183175100548e-5)
                * r
                + 7.8686913114561326e-4)
                * r
                + 0.014875361290850615)
                * r
                + 0.13692988092273580)
                * r
                + 0.59983220655588794)
                * r
                + 1.0)
    };
    if q < 0.0 {
        -x
    } else {
        x
    }
}

/// z of a two-sided 95 % interval: Φ⁻¹(0.975).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval (Wilson 1927, JASA 22(158), 209–212; recommended by Newcombe
/// 1998, Statistics in Medicine 17, 857–872) of `passes` successes in `n` trials at the
/// normal deviate `z`: `(low, high)`. Unlike the Wald interval p̂ ± z·√(p̂(1−p̂)/n), it stays
/// inside [0, 1] and is not empty at 0 or n successes, which is where a safety study's
/// pass rates sit. `n = 0` gives (0, 1): no information.
pub fn wilson_interval(passes: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = passes as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_newcombes_worked_examples() {
        // Newcombe (1998), Table I, method 3 (the score interval without continuity
        // correction), to the 4 decimals printed there.
        for (x, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let (l, h) = wilson_interval(x, n, Z_95);
            assert!((l - lo).abs() < 5e-5, "{x}/{n}: low {l} vs {lo}");
            assert!((h - hi).abs() < 5e-5, "{x}/{n}: high {h} vs {hi}");
        }
        // 0 of 20 by hand: the upper bound is z²/(n + z²) = 3.841459/23.841459.
        let (_, h) = wilson_interval(0, 20, Z_95);
        assert!((h - Z_95 * Z_95 / (20.0 + Z_95 * Z_95)).abs() < 1e-15);
    }

    #[test]
    fn quantile_inverts_the_cdf_and_matches_tables() {
        // Φ⁻¹(0.975) = 1.959963984540054 and Φ(1) = 0.841344746068543 (Abramowitz &
        // Stegun, Table 26.1, to the digits given there).
        assert!((normal_quantile(0.975) - Z_95).abs() < 1e-15);
        assert!((normal_cdf(1.0) - 0.841_344_746_068_543).abs() < 1e-15);
        assert!((normal_cdf(-3.0) - 0.001_349_898_031_630_095).abs() < 1e-17);
        for &p in &[1e-300, 1e-20, 1e-5, 0.01, 0.3, 0.5, 0.7, 0.99, 1.0 - 1e-12] {
            let x = normal_quantile(p);
            // Each tail from its own side, where it keeps its relative precision.
            let back = if p < 0.5 {
                normal_cdf(x)
            } else {
                normal_cdf(-x)
            };
            let want = if p < 0.5 { p } else { 1.0 - p };
            assert!(
                ((back - want) / want).abs() < 1e-12,
                "p = {p}: x = {x}, back {back}"
            );
        }
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!(normal_quantile(1.5).is_nan());
    }
}
