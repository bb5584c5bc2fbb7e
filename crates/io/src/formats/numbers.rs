//! Numbers in text formats, read as `str::parse` reads them, faster.
//!
//! `fast-float2` and a digit loop take the common spellings; anything they do
//! not consume whole goes to the standard library, so the meaning of every
//! field stays the standard library's.

/// The value `str::parse::<f32>` gives, by the fast path when it takes the whole field.
#[inline]
pub(crate) fn parse_f32(text: &[u8]) -> Option<f32> {
    match fast_float2::parse_partial::<f32, _>(text) {
        Ok((value, used)) if used == text.len() => Some(value),
        _ => std::str::from_utf8(text).ok()?.parse().ok(),
    }
}

/// The value `str::parse::<i64>` gives; plain digit runs skip the general parser.
#[inline]
pub(crate) fn parse_i64(text: &[u8]) -> Option<i64> {
    if !text.is_empty() && text.len() <= 18 && text.iter().all(u8::is_ascii_digit) {
        return Some(text.iter().fold(0i64, |n, &d| n * 10 + i64::from(d - b'0')));
    }
    if text.len() > 1
        && text[0] == b'-'
        && text.len() <= 19
        && text[1..].iter().all(u8::is_ascii_digit)
    {
        return Some(
            -text[1..]
                .iter()
                .fold(0i64, |n, &d| n * 10 + i64::from(d - b'0')),
        );
    }
    std::str::from_utf8(text).ok()?.parse().ok()
}

/// The value `str::parse::<f64>` gives, by the fast path when it takes the whole field.
#[inline]
pub(crate) fn parse_f64(text: &[u8]) -> Option<f64> {
    match fast_float2::parse_partial::<f64, _>(text) {
        Ok((value, used)) if used == text.len() => Some(value),
        _ => std::str::from_utf8(text).ok()?.parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_mean_what_the_standard_library_says() {
        for t in [
            "1",
            "-0",
            "+2.5",
            ".5",
            "1.",
            "1e3",
            "-1E-3",
            "inf",
            "-Infinity",
            "NaN",
        ] {
            let std: f32 = t.parse().unwrap();
            let ours = parse_f32(t.as_bytes()).unwrap();
            assert!(
                std.to_bits() == ours.to_bits() || std.is_nan() && ours.is_nan(),
                "{t}"
            );
        }
        for t in ["", "1e", "0x10", "1,5", "--1", "e5"] {
            assert_eq!(parse_f32(t.as_bytes()), None, "{t}");
        }
        for t in [
            "7",
            "+7",
            "-7",
            "000123",
            "9223372036854775807",
            "-9223372036854775808",
        ] {
            assert_eq!(parse_i64(t.as_bytes()), t.parse().ok(), "{t}");
        }
        for t in ["", "-", "+", "1.0", "99999999999999999999", "1a"] {
            assert_eq!(parse_i64(t.as_bytes()), None, "{t}");
        }
    }
}
