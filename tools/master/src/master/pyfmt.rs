//! Numbers in messages as the harness (Python) formats them.

/// Python's `format(x, ".3g")`.
pub(super) fn fmt_g3(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let e = format!("{x:.2e}");
    let (mantissa, exp) = e.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if (-4..3).contains(&exp) {
        strip(&format!("{x:.*}", (2 - exp) as usize))
    } else {
        format!("{}e{}{:02}", strip(mantissa), if exp < 0 { '-' } else { '+' }, exp.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::fmt_g3;

    #[test]
    fn formats_like_python_g3() {
        for (x, want) in [
            (2.0, "2"),
            (2.0004, "2"),
            (2.345, "2.35"),
            (0.000123456, "0.000123"),
            (1.5e-5, "1.5e-05"),
            (1234.0, "1.23e+03"),
            (999.6, "1e+03"),
            (12.0, "12"),
            (f64::NAN, "nan"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(fmt_g3(x), want, "{x}");
        }
    }
}
