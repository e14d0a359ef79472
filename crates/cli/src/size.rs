//! Byte sizes on the command line: `4G`, `512M`, `64K`, `1T` or plain bytes.

use std::str::FromStr;

/// A size in bytes, read from a whole number with an optional binary unit: `K`, `M`, `G`,
/// `T` (powers of 1024, as `KiB`... may also be written; `B` alone is bytes). Case does not
/// matter. Decimal units (`GB` = 10^9) are refused rather than guessed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ByteSize(pub u64);

impl FromStr for ByteSize {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let t = text.trim();
        let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
        let (digits, unit) = (&t[..split], t[split..].trim());
        let usage = || {
            format!(
                "`{text}` is not a size: give a whole number of bytes, or one with a unit K, M, \
                 G or T (powers of 1024), for example 4G or 512M"
            )
        };
        if digits.is_empty() {
            return Err(usage());
        }
        let shift = match unit.to_ascii_lowercase().as_str() {
            "" | "b" => 0,
            "k" | "kib" => 10,
            "m" | "mib" => 20,
            "g" | "gib" => 30,
            "t" | "tib" => 40,
            "kb" | "mb" | "gb" | "tb" => {
                return Err(format!(
                    "`{text}`: decimal units are ambiguous; write {}{} (powers of 1024) or the \
                     number of bytes",
                    digits,
                    &unit[..1].to_ascii_uppercase()
                ))
            }
            _ => return Err(usage()),
        };
        let n: u64 = digits.parse().map_err(|_| format!("`{text}` is too large a size"))?;
        n.checked_mul(1u64 << shift)
            .map(ByteSize)
            .ok_or_else(|| format!("`{text}` is too large a size (over 2^64 bytes)"))
    }
}

/// clap's value parser for a size flag whose field is plain bytes (`u64`).
pub fn bytes(text: &str) -> Result<u64, String> {
    text.parse::<ByteSize>().map(|b| b.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_are_powers_of_1024_and_plain_numbers_are_bytes() {
        assert_eq!(bytes("4G"), Ok(4 << 30));
        assert_eq!(bytes("512M"), Ok(512 << 20));
        assert_eq!(bytes("64K"), Ok(65_536));
        assert_eq!(bytes("2t"), Ok(2 << 40));
        assert_eq!(bytes("3GiB"), Ok(3 << 30));
        assert_eq!(bytes("1073741824"), Ok(1 << 30));
        assert_eq!(bytes("100B"), Ok(100));
        assert_eq!(bytes("0"), Ok(0));
    }

    #[test]
    fn bad_sizes_say_what_a_size_is() {
        for bad in ["", "G", "4X", "-4G", "1.5G", "4 GG"] {
            let e = bytes(bad).unwrap_err();
            assert!(e.contains("not a size") && e.contains("4G"), "{bad}: {e}");
        }
        assert!(bytes("4GB").unwrap_err().contains("write 4G"));
        assert!(bytes("16777216T").unwrap_err().contains("too large"));
        assert!(bytes("99999999999999999999").unwrap_err().contains("too large"));
    }
}
