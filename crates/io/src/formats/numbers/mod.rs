//! Numbers in text formats, read as `str::parse` reads them, faster.
//!
//! Two layers. [`parse_f32`], [`parse_i64`] and [`parse_f64`] take one field
//! already cut out of a line: `fast-float2` and a digit loop take the common
//! spellings, and anything they do not consume whole goes to the standard
//! library, so the meaning of every field stays the standard library's.
//!
//! [`scan_f32`] and [`scan_digits`] read a number in place, where it starts
//! in a buffer, eight digits at a time (SWAR: one `u64` holds eight bytes). They
//! take only the plain spellings writers emit (`[-]digits[.digits]`, at most
//! 19 digits and 11 after the point) and give up on anything else, so a caller
//! falls back to the field parsers above. Giving up is never wrong, only slower.
//!
//! Why the plain decimal path rounds correctly: with `m` (the digits as an
//! integer, below 2^53) and `e` (digits after the point, at most 11), `m` and
//! 10^e are exact in `f64`, so `m / 10^e` is the exact quotient `v` rounded
//! once, within 2^-53·v. Rounding that to `f32` gives `v` rounded to `f32`
//! unless an `f32` rounding boundary (a midpoint `N·2^p`, `N` odd and below
//! 2^25) lies strictly between `v` and the `f64` result. A midpoint other than
//! `v` itself is at least 2^p/5^e away from `v` (when p+e < 0; 10^-e otherwise,
//! as the difference is then a non-zero multiple of that), which exceeds
//! 2^-53·v whenever N·5^e < 2^53 (true for N < 2^25 and e ≤ 11) or m < 2^53. A
//! midpoint equal to `v` is exact in `f64`, and both roundings then break the
//! tie to even. The proptests below check this against `str::parse`.

#[cfg(target_arch = "x86_64")]
pub(crate) mod ssse3;

/// Elsewhere there is no SSSE3: the token cannot be made.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) mod ssse3 {
    /// Never made on this architecture.
    #[derive(Debug, Clone, Copy)]
    pub(crate) enum Ssse3 {}

    impl Ssse3 {
        pub(crate) fn detect() -> Option<Self> {
            None
        }
    }
}

/// How a fast path reads one plain decimal: [`Swar`] anywhere, or
/// [`ssse3::Ssse3`] where the processor has it. Same results either way.
pub(crate) trait ScanDecimal: Copy {
    /// [`scan_f32`].
    fn scan_f32(self, bytes: &[u8], i: usize) -> Option<(f32, usize)>;
}

/// Numbers read eight bytes at a time, on any processor.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Swar;

impl ScanDecimal for Swar {
    #[inline(always)]
    fn scan_f32(self, bytes: &[u8], i: usize) -> Option<(f32, usize)> {
        scan_f32(bytes, i)
    }
}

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

/// Digits after the point the plain decimal path takes (see the module docs).
const MAX_FRACTION_DIGITS: usize = 11;

/// Powers of ten exact in `f64`, for the plain decimal path.
const POW10_F64: [f64; MAX_FRACTION_DIGITS + 1] =
    [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11];

const POW10_U64: [u64; 20] = {
    let mut p = [1u64; 20];
    let mut i = 1;
    while i < 20 {
        p[i] = p[i - 1] * 10;
        i += 1;
    }
    p
};

/// The eight bytes at `bytes[i..]`, little-endian, zero past the end
/// (a zero byte is not a digit, so a number never runs past the buffer).
#[inline(always)]
fn load8(bytes: &[u8], i: usize) -> u64 {
    match bytes.get(i..i + 8) {
        Some(b) => u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
        None => {
            let mut b = [0u8; 8];
            let tail = bytes.get(i..).unwrap_or_default();
            b[..tail.len()].copy_from_slice(tail);
            u64::from_le_bytes(b)
        }
    }
}

/// How many of the eight bytes in `word`, from the lowest, are ASCII digits.
#[inline(always)]
fn leading_digits(word: u64) -> usize {
    const ONES: u64 = 0x0101_0101_0101_0101;
    // A byte is a digit when its high nibble is 3 and adding 6 keeps it 3. A
    // carry out of a non-digit byte only disturbs the bytes above it.
    let high = (word & (0xF0 * ONES)) ^ (0x30 * ONES);
    let plus6 = (word.wrapping_add(0x06 * ONES) & (0xF0 * ONES)) ^ (0x30 * ONES);
    ((high | plus6).trailing_zeros() / 8) as usize
}

/// Eight `'0'` bytes.
const ZEROS: u64 = 0x3030_3030_3030_3030;

/// A mask of the lowest `n` (0 to 8) bytes.
#[inline(always)]
fn low_bytes(n: usize) -> u64 {
    u64::MAX.checked_shr(64 - 8 * n as u32).unwrap_or(0)
}

/// The value of eight digit values (0 to 9 each, the first digit lowest).
#[inline(always)]
fn eight_digits(v: u64) -> u64 {
    // Pairs, then quads, then the whole word.
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    let v = ((v & 0x00FF_0000_00FF)
        .wrapping_mul(100 + (1_000_000 << 32))
        .wrapping_add(((v >> 16) & 0x00FF_0000_00FF).wrapping_mul(1 + (10_000 << 32))))
        >> 32;
    v & 0xFFFF_FFFF
}

/// The value of the lowest `n` (0 to 8) digit bytes of `word`.
#[inline(always)]
fn digits_value(word: u64, n: usize) -> u64 {
    // Shifted up so that the missing leading digits read as zeros (all of
    // them when n = 0, where the shift would be 64).
    let keep = 0u64.wrapping_sub(u64::from(n != 0));
    eight_digits((word.wrapping_sub(ZEROS) << ((64 - 8 * n) & 63)) & keep)
}

/// The digits among the eight bytes at `bytes[i..]`: their value and count
/// (8 when the run may go on).
#[inline(always)]
pub(crate) fn scan_digit_word(bytes: &[u8], i: usize) -> (u64, usize) {
    let word = load8(bytes, i);
    let n = leading_digits(word);
    (digits_value(word, n), n)
}

/// The run of ASCII digits at `bytes[i..]`: its value and length, or `None`
/// past 19 digits (more than a `u64` surely holds).
#[inline]
pub(crate) fn scan_digits(bytes: &[u8], i: usize) -> Option<(u64, usize)> {
    let mut value = 0u64;
    let mut count = 0usize;
    loop {
        let word = load8(bytes, i + count);
        let n = leading_digits(word);
        if n == 0 {
            return Some((value, count));
        }
        if count + n > 19 {
            return None;
        }
        value = value * POW10_U64[n] + digits_value(word, n);
        count += n;
        if n < 8 {
            return Some((value, count));
        }
    }
}

/// A plain decimal (`[-]digits[.digits]`) at `bytes[i..]`, rounded to `f32`
/// as `str::parse` rounds it, and the index just past it; `None` for any other
/// spelling (the caller then parses the field the general way). The byte
/// after the number is the caller's to check.
#[inline(always)]
pub(crate) fn scan_f32(bytes: &[u8], i: usize) -> Option<(f32, usize)> {
    // The usual shape, up to 7 digits, a point and up to 11 digits, is read
    // with one word for the whole part and two for the fraction, with few
    // branches: the sign and digit counts vary from number to number and
    // would be mispredicted. The fraction is read as exactly 11 digits, zeros
    // after its last, so the divisor is always 10^11.
    let negative = bytes.get(i) == Some(&b'-');
    let start = i + usize::from(negative);
    let word = load8(bytes, start);
    let whole_digits = leading_digits(word);
    if whole_digits == 8 {
        return scan_f32_long(bytes, i);
    }
    let whole = digits_value(word, whole_digits);
    let point = start + whole_digits;
    let sign = u32::from(negative) << 31;
    if bytes.get(point) != Some(&b'.') {
        // Below 10^7: exact in `f32`.
        return (whole_digits > 0)
            .then(|| (f32::from_bits((whole as f32).to_bits() | sign), point));
    }
    let first = load8(bytes, point + 1);
    let n1 = leading_digits(first);
    let second = load8(bytes, point + 9);
    let n2 = leading_digits(second) * usize::from(n1 == 8);
    if n2 > MAX_FRACTION_DIGITS - 8 || whole_digits + n1 == 0 {
        return None;
    }
    let first = eight_digits(first.wrapping_sub(ZEROS) & low_bytes(n1));
    let s = second.wrapping_sub(ZEROS) & low_bytes(n2);
    let last3 = (s & 0xFF) * 100 + ((s >> 8) & 0xFF) * 10 + ((s >> 16) & 0xFF);
    // Below 10^7 · 10^11 + 10^11: no overflow.
    let mantissa = whole * POW10_U64[MAX_FRACTION_DIGITS] + first * 1000 + last3;
    if mantissa >= 1 << 53 {
        return scan_f32_long(bytes, i);
    }
    let magnitude = (mantissa as f64 / POW10_F64[MAX_FRACTION_DIGITS]) as f32;
    Some((
        f32::from_bits(magnitude.to_bits() | sign),
        point + 1 + n1 + n2,
    ))
}

/// [`scan_f32`] for a whole part of 8 digits or more.
#[cold]
fn scan_f32_long(bytes: &[u8], i: usize) -> Option<(f32, usize)> {
    let negative = bytes.get(i) == Some(&b'-');
    let mut j = i + usize::from(negative);
    let (whole, whole_digits) = scan_digits(bytes, j)?;
    j += whole_digits;
    let (fraction, fraction_digits) = if bytes.get(j) == Some(&b'.') {
        let (f, n) = scan_digits(bytes, j + 1)?;
        j += 1 + n;
        (f, n)
    } else {
        (0, 0)
    };
    let digits = whole_digits + fraction_digits;
    if digits == 0 || digits > 19 || fraction_digits > MAX_FRACTION_DIGITS {
        return None;
    }
    // Below 10^19 < 2^64: no overflow.
    let mantissa = whole * POW10_U64[fraction_digits] + fraction;
    if mantissa >= 1 << 53 {
        return None;
    }
    let magnitude = (mantissa as f64 / POW10_F64[fraction_digits]) as f32;
    Some((if negative { -magnitude } else { magnitude }, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn same_f32(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan()
    }

    /// `scan_f32` on `text` alone: `Some` only if it takes the whole text.
    fn scan_whole(text: &str) -> Option<f32> {
        scan_f32(text.as_bytes(), 0)
            .filter(|&(_, end)| end == text.len())
            .map(|(v, _)| v)
    }

    #[test]
    fn plain_decimals_scan_and_others_give_up() {
        for (t, v) in [
            ("0", 0.0f32),
            ("-0", -0.0),
            ("-0.000", -0.0),
            ("1.", 1.0),
            (".5", 0.5),
            ("-.25", -0.25),
            ("0.70710677", 0.707_106_77),
            ("12345678901", 12_345_678_901.0),
            ("0.00012345678", 0.000_123_456_78),
        ] {
            assert!(same_f32(scan_whole(t).unwrap(), v), "{t}");
        }
        // Not taken whole: left to the general parser.
        for t in [
            "",
            "-",
            ".",
            "+1",
            "1e3",
            "inf",
            "nan",
            "0.000000000001",
            "12345678901234567890",
        ] {
            assert_eq!(scan_whole(t), None, "{t}");
        }
        assert_eq!(scan_f32(b"2.5 x", 0), Some((2.5, 3)));
        assert_eq!(scan_f32(b"v 7", 2), Some((7.0, 3)));
        assert_eq!(scan_digits(b"00123/4", 0), Some((123, 5)));
        assert_eq!(scan_digits(b"x", 0), Some((0, 0)));
        assert_eq!(
            scan_digits(b"1234567890123456789", 0),
            Some((1_234_567_890_123_456_789, 19))
        );
        assert_eq!(scan_digits(b"12345678901234567890", 0), None);
        // Bytes on either side of the digit range.
        assert_eq!(scan_digits(b"/:9\xff", 2), Some((9, 1)));
        assert_eq!(scan_digits(&[b'5', 0xFA, b'1'], 0), Some((5, 1)));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        #[test]
        fn every_f32_written_shortest_scans_back_bit_for_bit(bits in any::<u32>()) {
            let x = f32::from_bits(bits);
            let text = x.to_string();
            if let Some(v) = scan_whole(&text) {
                prop_assert!(same_f32(v, x), "{text}");
            }
        }

        #[test]
        fn plain_decimals_round_as_the_standard_library(
            negative in any::<bool>(),
            whole in "[0-9]{0,10}",
            fraction in "[0-9]{0,12}",
            point in any::<bool>(),
        ) {
            let text = format!(
                "{}{whole}{}{fraction}",
                if negative { "-" } else { "" },
                if point || fraction.is_empty() { "." } else { "" }
            );
            let std = text.parse::<f32>().ok();
            match scan_whole(&text) {
                Some(v) => prop_assert!(same_f32(v, std.unwrap()), "{text}"),
                None => prop_assert!(
                    std.is_none() || fraction.len() > MAX_FRACTION_DIGITS
                        || whole.len() + fraction.len() > 15,
                    "{text} gave up"
                ),
            }
        }

        /// Decimals next to an `f32` rounding boundary, the hardest to round.
        #[test]
        fn decimals_beside_midpoints_round_as_the_standard_library(
            bits in 0x3000_0000u32..0x5000_0000,
            places in 0usize..=11,
        ) {
            let x = f32::from_bits(bits);
            let mid = (f64::from(x) + f64::from(f32::from_bits(bits + 1))) / 2.0;
            for text in [format!("{mid:.places$}"), format!("{:.places$}", mid.next_up()), format!("{:.places$}", mid.next_down())] {
                if let Some(v) = scan_whole(&text) {
                    prop_assert!(same_f32(v, text.parse().unwrap()), "{text}");
                }
            }
        }
    }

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
