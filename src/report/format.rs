//! Numbers as the report prints them: three significant digits, a unit, and the form that
//! reads best for the quantity (`1.86e-5`, `12.3 s`, `4.2%`, `1,310,720`). `summary.json`
//! keeps the full values; only the page rounds.

use serde_json::Value;

/// Significant digits the page shows: enough to compare two metrics, few enough to read.
const DIGITS: usize = 3;

/// `x` to three significant digits: fixed notation from 0.001 to below a million
/// (`0.0123`, `12.3`, `12,346`), scientific outside it (`1.86e-5`, `2.5e9`), trailing zeros
/// dropped.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "not a number".into()
        } else if x > 0.0 {
            "∞".into()
        } else {
            "-∞".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs().log10().floor() as i32;
    if !(-3..6).contains(&magnitude) {
        let text = format!("{:.*e}", DIGITS - 1, x);
        let (mantissa, exponent) = text.split_once('e').expect("`{:e}` has an exponent");
        return format!("{}e{exponent}", trim_zeros(mantissa));
    }
    let decimals = (DIGITS as i32 - 1 - magnitude).max(0) as usize;
    let text = format!("{x:.decimals$}");
    if decimals == 0 { grouped(&text) } else { trim_zeros(&text).to_string() }
}

/// A count with thousands separators: `1,310,720`.
pub fn count(n: u64) -> String {
    grouped(&n.to_string())
}

/// A duration: `412 ms` below a second, `12.3 s` below a minute, `4 min 05 s` below an hour,
/// `2 h 03 min` beyond.
pub fn seconds(s: f64) -> String {
    if !s.is_finite() || s < 0.0 {
        return number(s);
    }
    if s < 1.0 {
        return format!("{} ms", number(s * 1e3));
    }
    if s < 60.0 {
        return format!("{} s", number(s));
    }
    let whole = s.round() as u64;
    if whole < 3600 {
        format!("{} min {:02} s", whole / 60, whole % 60)
    } else {
        format!("{} h {:02} min", whole / 3600, whole % 3600 / 60)
    }
}

/// A fraction as a percentage: 0.042 → `4.2%`, 0.0003 → `0.03%`.
pub fn percent(fraction: f64) -> String {
    format!("{}%", number(100.0 * fraction))
}

/// A stage's metric as the page shows it, chosen by its name's suffix: `*seconds` and `*_s`
/// as durations, `*fraction` and `coverage` as percentages, `*_cd_m2` in cd/m², `*_px` in
/// pixels, `*_per_second` as a rate, counts with separators, booleans as yes/no, text as
/// it is.
pub fn metric(name: &str, value: &Value) -> String {
    let leaf = name.rsplit('.').next().unwrap_or(name);
    match value {
        Value::Bool(b) => (if *b { "yes" } else { "no" }).into(),
        Value::String(s) => s.clone(),
        Value::Null => "none".into(),
        Value::Number(n) => {
            if let Some(c) = n.as_u64() {
                return with_unit(leaf, count(c), c as f64);
            }
            let x = n.as_f64().expect("a JSON number is an f64");
            if leaf == "seconds" || leaf.ends_with("_seconds") || leaf.ends_with("_s") {
                seconds(x)
            } else if leaf.ends_with("fraction") || leaf == "coverage" {
                percent(x)
            } else {
                with_unit(leaf, number(x), x)
            }
        }
        other => other.to_string(),
    }
}

/// A file or experiment name as words: `crop_left_wall` → `Crop left wall`,
/// `cornell-box` → `Cornell box`.
pub fn readable(name: &str) -> String {
    let words = name.replace(['_', '-'], " ");
    let mut chars = words.chars();
    chars.next().map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

/// `text` followed by the unit `leaf`'s suffix names, if any.
fn with_unit(leaf: &str, text: String, x: f64) -> String {
    let unit = if leaf.ends_with("_cd_m2") {
        " cd/m²"
    } else if leaf.ends_with("_px") {
        " px"
    } else if leaf.ends_with("_nm") {
        " nm"
    } else if leaf.ends_with("_per_second") {
        " /s"
    } else if leaf == "seconds" || leaf.ends_with("_seconds") {
        return seconds(x);
    } else {
        ""
    };
    text + unit
}

/// `1234567` → `1,234,567` (an optional sign kept in front).
fn grouped(digits: &str) -> String {
    let (sign, digits) = digits.strip_prefix('-').map_or(("", digits), |d| ("-", d));
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    format!("{sign}{out}")
}

/// `1.500` → `1.5`, `2.000` → `2`; text without a decimal point as it is.
fn trim_zeros(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_keep_three_significant_digits() {
        assert_eq!(number(0.0000186234), "1.86e-5");
        assert_eq!(number(-0.0000186234), "-1.86e-5");
        assert_eq!(number(2.5e9), "2.5e9");
        assert_eq!(number(0.0123456), "0.0123");
        assert_eq!(number(0.001), "0.001");
        assert_eq!(number(12.3456), "12.3");
        assert_eq!(number(1.5), "1.5");
        assert_eq!(number(2.0), "2");
        assert_eq!(number(12345.6), "12,346");
        assert_eq!(number(999_999.0), "999,999");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(f64::NAN), "not a number");
    }

    #[test]
    fn durations_read_in_the_unit_that_fits() {
        assert_eq!(seconds(0.4123), "412 ms");
        assert_eq!(seconds(0.0005), "0.5 ms");
        assert_eq!(seconds(12.34), "12.3 s");
        assert_eq!(seconds(245.0), "4 min 05 s");
        assert_eq!(seconds(7380.0), "2 h 03 min");
    }

    #[test]
    fn fractions_and_counts() {
        assert_eq!(percent(0.042), "4.2%");
        assert_eq!(percent(0.0027), "0.27%");
        assert_eq!(count(1_310_720), "1,310,720");
        assert_eq!(count(24), "24");
    }

    #[test]
    fn names_read_as_words() {
        assert_eq!(readable("crop_left_wall"), "Crop left wall");
        assert_eq!(readable("cornell-box"), "Cornell box");
        assert_eq!(readable(""), "");
    }

    #[test]
    fn a_metric_is_formatted_by_its_name() {
        assert_eq!(metric("preview_exposure", &json!(0.0000186234)), "1.86e-5");
        assert_eq!(metric("seconds", &json!(12.34)), "12.3 s");
        assert_eq!(metric("paths", &json!(1_310_720)), "1,310,720");
        assert_eq!(metric("mean_luminance_cd_m2", &json!(9882.3155)), "9,882 cd/m²");
        assert_eq!(metric("shift_x_px", &json!(0.25)), "0.25 px");
        assert_eq!(metric("paths_per_second", &json!(1_123_548.7)), "1.12e6 /s");
        assert_eq!(metric("chart.patch_01.coverage", &json!(0.5)), "50%");
        assert_eq!(metric("beyond_noise", &json!(true)), "yes");
        assert_eq!(metric("material_models", &json!("1 lambertian")), "1 lambertian");
        assert_eq!(metric("bins_for_max_de00_below_1", &Value::Null), "none");
    }
}
