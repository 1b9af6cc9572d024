//! Enums on the wire travel as `u8` codes: a byte in shared memory is untrusted, and reading an
//! invalid discriminant straight into a Rust enum would be undefined behaviour.

use crate::validate::Rejection;

/// An enum with a `u8` wire code.
pub trait WireCode: Sized + Copy + 'static {
    /// Every variant.
    const ALL: &'static [Self];
    /// The variant's code.
    fn code(self) -> u8;
    /// Decodes `code`, naming `field` in the rejection.
    fn decode(field: &'static str, code: u8) -> Result<Self, Rejection> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.code() == code)
            .ok_or(Rejection::UnknownCode {
                field,
                value: u32::from(code),
            })
    }
}

/// Declares a `#[repr(u8)]` enum with explicit codes and its [`WireCode`] impl.
#[macro_export]
macro_rules! wire_code {
    ($(#[$meta:meta])* pub enum $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name { $($(#[$vmeta])* $variant = $code),+ }

        impl $crate::wire_code::WireCode for $name {
            const ALL: &'static [Self] = &[$(Self::$variant),+];
            fn code(self) -> u8 {
                self as u8
            }
        }
    };
}
