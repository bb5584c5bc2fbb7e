//! Blanks, line ends and small integers on the fast paths of the text readers.
//!
//! The OBJ and ASCII PLY readers read plain lines in place; these helpers
//! accept only the narrow spellings the fast paths take (blanks are spaces and
//! tabs, a line ends in `\n`, `\r\n` or the end of the buffer), so that
//! anything else falls back to the readers' general line parsers.

use crate::formats::numbers::scan_digit_word;

/// The byte at `i`, or 0 past the end (callers tell a NUL byte from the end by `i`).
#[inline(always)]
pub(crate) fn byte(text: &[u8], i: usize) -> u8 {
    text.get(i).copied().unwrap_or(0)
}

/// Blanks between fields on the fast path.
#[inline(always)]
pub(crate) fn is_blank(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

#[inline(always)]
pub(crate) fn skip_blanks(text: &[u8], mut i: usize) -> usize {
    while is_blank(byte(text, i)) {
        i += 1;
    }
    i
}

/// After the last field at `i`: blanks, an optional `\r`, then a newline or
/// the end. The index past the line, or `None` if something else follows.
#[inline(always)]
pub(crate) fn line_end(text: &[u8], i: usize) -> Option<usize> {
    let i = skip_blanks(text, i);
    let i = i + usize::from(byte(text, i) == b'\r');
    if byte(text, i) == b'\n' {
        Some(i + 1)
    } else if i >= text.len() {
        Some(i)
    } else {
        None
    }
}

/// A run of digits at `j` read as an index or count: its value (0 if there is
/// no digit) and length, or `None` for 8 digits or more (left to the general path).
#[inline(always)]
pub(crate) fn scan_index(text: &[u8], j: usize) -> Option<(u64, usize)> {
    let (value, n) = scan_digit_word(text, j);
    (n < 8).then_some((value, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_end_only_in_the_plain_ways() {
        assert_eq!(line_end(b"  \nx", 0), Some(3));
        assert_eq!(line_end(b"\r\n", 0), Some(2));
        assert_eq!(line_end(b" \t", 0), Some(2));
        assert_eq!(line_end(b"\r", 0), Some(1));
        for bad in [&b" x\n"[..], b"\r\r\n", b"\x0c\n", b"\0"] {
            assert_eq!(line_end(bad, 0), None, "{bad:?}");
        }
        assert_eq!(scan_index(b"1234567/", 0), Some((1_234_567, 7)));
        assert_eq!(scan_index(b"12345678", 0), None);
        assert_eq!(scan_index(b"-1", 0), Some((0, 0)));
    }
}
