//! Fixed-capacity UTF-8 text for the wire.

use crate::validate::{Rejection, count};
use iceoryx2::prelude::ZeroCopySend;

/// Capacity of a [`Text`] in bytes.
pub const TEXT_CAPACITY: usize = 254;

/// UTF-8 text of at most [`TEXT_CAPACITY`] bytes, stored inline. The bytes past `len` are zero
/// when written by [`Text::new`]; a reader never trusts `len` or the encoding before
/// [`Text::as_str`] has checked them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Text {
    /// Number of valid bytes in `bytes`.
    pub len: u16,
    /// The UTF-8 bytes.
    pub bytes: [u8; TEXT_CAPACITY],
}

impl Default for Text {
    fn default() -> Self {
        Self {
            len: 0,
            bytes: [0; TEXT_CAPACITY],
        }
    }
}

impl Text {
    /// Copies `s`, truncated at a character boundary to [`TEXT_CAPACITY`] bytes.
    pub fn new(s: &str) -> Self {
        let mut end = s.len().min(TEXT_CAPACITY);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut text = Self::default();
        text.bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        text.len = end as u16;
        text
    }

    /// The text, if `len` is in range and the bytes are UTF-8. `field` names it in the rejection.
    pub fn checked(&self, field: &'static str) -> Result<&str, Rejection> {
        count(field, u64::from(self.len), TEXT_CAPACITY)?;
        core::str::from_utf8(&self.bytes[..self.len as usize]).map_err(|e| Rejection::InvalidUtf8 {
            field,
            valid_up_to: e.valid_up_to() as u32,
        })
    }

    /// Appends `s`, truncated at a character boundary where the capacity ends.
    pub fn push_str(&mut self, s: &str) {
        let len = usize::from(self.len).min(TEXT_CAPACITY);
        let mut end = s.len().min(TEXT_CAPACITY - len);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        self.bytes[len..len + end].copy_from_slice(&s.as_bytes()[..end]);
        self.len = (len + end) as u16;
    }

    /// The text of a validated sample; empty if it was not valid (never panics).
    pub fn as_str(&self) -> &str {
        self.checked("text").unwrap_or("")
    }
}

/// `write!` into a text without allocating; what does not fit is cut off.
impl core::fmt::Write for Text {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.push_str(s);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pushes_and_writes_up_to_the_capacity() {
        use core::fmt::Write;
        let mut text = Text::new("is it ");
        let colour = "red";
        write!(text, "the {colour} one?").unwrap();
        assert_eq!(text.as_str(), "is it the red one?");
        text.push_str(&"é".repeat(200));
        assert_eq!(text.len as usize, TEXT_CAPACITY);
        assert!(text.checked("t").is_ok());
    }

    #[test]
    fn truncates_at_a_char_boundary() {
        let long = "é".repeat(200); // 400 bytes
        let text = Text::new(&long);
        assert_eq!(text.len as usize, TEXT_CAPACITY);
        assert_eq!(text.as_str().chars().count(), TEXT_CAPACITY / 2);
    }

    #[test]
    fn rejects_bad_length_and_bad_utf8() {
        let mut text = Text::new("give me the apple");
        assert_eq!(text.checked("q"), Ok("give me the apple"));
        text.bytes[2] = 0xff;
        assert!(matches!(
            text.checked("q"),
            Err(Rejection::InvalidUtf8 { valid_up_to: 2, .. })
        ));
        text.len = TEXT_CAPACITY as u16 + 1;
        assert!(matches!(
            text.checked("q"),
            Err(Rejection::CountOutOfRange { .. })
        ));
    }
}
