//! [`scan_f32`](super::scan_f32) with 16 bytes at a time, on x86-64
//! processors with SSSE3 (every one since about 2008; checked at run time).
//!
//! The scalar scanner finds the whole part, then the point, then the
//! fraction, each word waiting for the one before. Here one load holds the
//! whole number: two byte compares give the digits and the point, a shuffle
//! from a table (by the digit counts on either side of the point) drops the
//! point and lines the digits up at the right, and three multiply-adds turn
//! them into one integer. The rounding is the scalar path's (an integer below
//! 2^53 divided by an exact power of ten, see the parent module), so a number
//! read here has the very bits the scalar path gives it. Anything else (a
//! number that does not end within the 16 bytes, more than 7 digits before
//! the point or 11 after it, fewer than 16 bytes left) goes to the scalar path.

use std::arch::x86_64::{
    __m128i, _mm_cmpeq_epi8, _mm_cvtsi128_si64, _mm_load_si128, _mm_loadu_si128, _mm_madd_epi16,
    _mm_maddubs_epi16, _mm_min_epu8, _mm_movemask_epi8, _mm_packs_epi32, _mm_set1_epi8,
    _mm_set1_epi16, _mm_set1_epi32, _mm_shuffle_epi8, _mm_sub_epi8,
};

use super::{MAX_FRACTION_DIGITS, POW10_F64};

/// Digits before the point the vector path takes.
const MAX_WHOLE_DIGITS: usize = 7;

/// Proof that the processor has SSSE3, made only by [`Ssse3::detect`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ssse3(());

impl Ssse3 {
    /// `Some` when this processor has SSSE3.
    pub(crate) fn detect() -> Option<Self> {
        std::is_x86_feature_detected!("ssse3").then_some(Self(()))
    }
}

impl super::ScanDecimal for Ssse3 {
    /// Inlined into a caller compiled for SSSE3 (a `#[target_feature(enable =
    /// "ssse3")]` function), the vector code is inlined too; elsewhere it is a call.
    #[inline(always)]
    fn scan_f32(self, bytes: &[u8], i: usize) -> Option<(f32, usize)> {
        // SAFETY: an `Ssse3` is only made where the processor has SSSE3.
        #[allow(unsafe_code)]
        unsafe {
            scan_f32(self, bytes, i)
        }
    }
}

/// Shuffles that drop the point and right-align the digits: entry
/// `whole * (MAX_FRACTION_DIGITS + 1) + fraction` takes the `whole` digits
/// before the point (at bytes `0..whole`) and the `fraction` after it (from
/// byte `whole + 1`) to the last `whole + fraction` bytes; 0x80 makes a zero.
#[repr(align(16))]
struct Shuffles([[u8; 16]; (MAX_WHOLE_DIGITS + 1) * (MAX_FRACTION_DIGITS + 1)]);

static SHUFFLES: Shuffles = {
    let mut table = [[0x80u8; 16]; (MAX_WHOLE_DIGITS + 1) * (MAX_FRACTION_DIGITS + 1)];
    let mut whole = 0;
    while whole <= MAX_WHOLE_DIGITS {
        let mut fraction = 0;
        while fraction <= MAX_FRACTION_DIGITS {
            let digits = whole + fraction;
            if digits <= 16 {
                let mut k = 0;
                while k < digits {
                    let source = if k < whole { k } else { k + 1 };
                    table[whole * (MAX_FRACTION_DIGITS + 1) + fraction][16 - digits + k] =
                        source as u8;
                    k += 1;
                }
            }
            fraction += 1;
        }
        whole += 1;
    }
    Shuffles(table)
};

/// [`scan_f32`](super::scan_f32), the same result for every input.
#[target_feature(enable = "ssse3")]
#[inline]
pub(crate) fn scan_f32(_: Ssse3, bytes: &[u8], i: usize) -> Option<(f32, usize)> {
    let negative = bytes.get(i) == Some(&b'-');
    let start = i + usize::from(negative);
    let Some(window) = bytes.get(start..start + 16) else {
        return scalar(bytes, i);
    };
    // SAFETY: `window` has 16 bytes; the load needs no alignment.
    #[allow(unsafe_code)]
    let text = unsafe { _mm_loadu_si128(window.as_ptr().cast::<__m128i>()) };
    let values = _mm_sub_epi8(text, _mm_set1_epi8(b'0' as i8));
    let is_digit = _mm_cmpeq_epi8(_mm_min_epu8(values, _mm_set1_epi8(9)), values);
    let digits = _mm_movemask_epi8(is_digit) as u32;
    let points = _mm_movemask_epi8(_mm_cmpeq_epi8(text, _mm_set1_epi8(b'.' as i8))) as u32;
    // Bit 16 stops the counts at the window's end.
    let whole = (!digits | 1 << 16).trailing_zeros() as usize;
    let (fraction, end) = if points >> whole & 1 == 1 {
        // The shifted mask has no digit past the window: the count stops there.
        let fraction = (!(digits >> (whole + 1))).trailing_zeros() as usize;
        (fraction, whole + 1 + fraction)
    } else {
        (0, whole)
    };
    if end >= 16 || whole > MAX_WHOLE_DIGITS || fraction > MAX_FRACTION_DIGITS {
        return scalar(bytes, i);
    }
    if whole + fraction == 0 {
        return None;
    }
    let shuffle = &SHUFFLES.0[whole * (MAX_FRACTION_DIGITS + 1) + fraction];
    // SAFETY: the table is 16-byte aligned and each entry is 16 bytes.
    #[allow(unsafe_code)]
    let shuffle = unsafe { _mm_load_si128(shuffle.as_ptr().cast::<__m128i>()) };
    let aligned = _mm_shuffle_epi8(values, shuffle);
    // Digit pairs, then fours, then eights: [high 8 digits, low 8 digits, ...].
    let pairs = _mm_maddubs_epi16(aligned, _mm_set1_epi16(0x010A));
    let fours = _mm_madd_epi16(pairs, _mm_set1_epi32(0x0001_0064));
    let fours = _mm_packs_epi32(fours, fours);
    let eights = _mm_madd_epi16(fours, _mm_set1_epi32(0x0001_2710));
    let both = _mm_cvtsi128_si64(eights) as u64;
    // `end` < 16 leaves at most 14 digits: below 10^14 < 2^53.
    let mantissa = (both & 0xFFFF_FFFF) * 100_000_000 + (both >> 32);
    let magnitude = (mantissa as f64 / POW10_F64[fraction]) as f32;
    let sign = u32::from(negative) << 31;
    Some((f32::from_bits(magnitude.to_bits() | sign), start + end))
}

/// The scalar path, out of line: it is rare here, and inlined it would make
/// the vector path too large to be inlined into its callers.
#[cold]
#[inline(never)]
fn scalar(bytes: &[u8], i: usize) -> Option<(f32, usize)> {
    super::scan_f32(bytes, i)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn both(text: &[u8], i: usize) -> (Option<(f32, usize)>, Option<(f32, usize)>) {
        let ssse3 = Ssse3::detect().expect("tests run on processors with SSSE3");
        // SAFETY: `detect` found SSSE3.
        #[allow(unsafe_code)]
        let vector = unsafe { scan_f32(ssse3, text, i) };
        (vector, super::super::scan_f32(text, i))
    }

    fn same(a: Option<(f32, usize)>, b: Option<(f32, usize)>) -> bool {
        match (a, b) {
            (Some((x, i)), Some((y, j))) => x.to_bits() == y.to_bits() && i == j,
            (None, None) => true,
            _ => false,
        }
    }

    #[test]
    fn the_shuffles_line_the_digits_up_at_the_right() {
        // `12.345`: whole 2, fraction 3 -> digits 1 2 3 4 5 in the last five bytes.
        let entry = SHUFFLES.0[2 * (MAX_FRACTION_DIGITS + 1) + 3];
        assert_eq!(entry[11..], [0, 1, 3, 4, 5]);
        assert!(entry[..11].iter().all(|&b| b == 0x80));
    }

    #[test]
    fn plain_numbers_read_as_the_scalar_path_reads_them() {
        let padding = b"                ";
        for t in [
            "0",
            "-0",
            "-0.000",
            "1.",
            ".5",
            "-.25",
            "0.70710677",
            "1234567.89012345",
            "-0.022823343",
            "12345678",
            "0.00012345678",
            "0.000000000001",
            "1e3",
            "-",
            ".",
            "+1",
            "9999999.99999999999",
            "5 ",
            "3.25/",
            "-x",
        ] {
            let mut text = t.as_bytes().to_vec();
            text.extend_from_slice(padding);
            let (vector, scalar) = both(&text, 0);
            assert!(same(vector, scalar), "{t}: {vector:?} against {scalar:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn any_text_reads_as_the_scalar_path_reads_it(
            text in "[-]?[0-9]{0,9}[.]?[0-9]{0,13}[ \n/e.x-]?[0-9 ]{0,20}",
            at in 0usize..3,
        ) {
            let at = at.min(text.len());
            let (vector, scalar) = both(text.as_bytes(), at);
            prop_assert!(same(vector, scalar), "{text:?} at {at}: {vector:?} against {scalar:?}");
        }

        #[test]
        fn every_f32_written_shortest_reads_back_bit_for_bit(bits in any::<u32>(), tail in "[ \n]{1}[0-9 ]{0,16}") {
            let x = f32::from_bits(bits);
            let text = format!("{x}{tail}");
            let (vector, scalar) = both(text.as_bytes(), 0);
            prop_assert!(same(vector, scalar), "{text:?}");
            if let Some((v, _)) = vector {
                prop_assert_eq!(v.to_bits(), x.to_bits(), "{}", text);
            }
        }
    }
}
