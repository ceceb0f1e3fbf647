//! The Color Names lookup table (`CNnorm`, 32768 x 10, spec 6.3).
//!
//! The table is part of the algorithm, like a constant: it is built in
//! ([`ColorNames::builtin`], the file beside this module, SHA-256
//! b40dfd1f...f405142), and another one can be read from bytes.

use std::sync::{Arc, OnceLock};

use thiserror::Error;

/// Values per table row.
pub const CN_CHANNELS: usize = 10;
const ROWS: usize = 32768;
/// Size of the little-endian f32 table file.
pub const CN_TABLE_BYTES: usize = ROWS * CN_CHANNELS * 4;

#[derive(Debug, Error, PartialEq, Eq)]
#[error("Color Names table must be {CN_TABLE_BYTES} bytes (32768 x 10 little-endian f32), got {0}")]
pub struct ColorNamesSizeError(pub usize);

/// The Color Names table.
#[derive(Debug, Clone)]
pub struct ColorNames {
    rows: Vec<[f32; CN_CHANNELS]>,
}

impl ColorNames {
    /// The built-in table, parsed once per process.
    pub fn builtin() -> Arc<ColorNames> {
        static TABLE: OnceLock<Arc<ColorNames>> = OnceLock::new();
        TABLE
            .get_or_init(|| {
                let bytes = include_bytes!("cn_table_32768x10_f32le.bin");
                Arc::new(ColorNames::from_bytes(bytes).expect("the built-in table has its size"))
            })
            .clone()
    }

    /// Parses the table from the bytes of `cn_table_32768x10_f32le.bin`.
    pub fn from_bytes(bytes: &[u8]) -> Result<ColorNames, ColorNamesSizeError> {
        if bytes.len() != CN_TABLE_BYTES {
            return Err(ColorNamesSizeError(bytes.len()));
        }
        let rows = bytes
            .chunks_exact(4 * CN_CHANNELS)
            .map(|row| {
                std::array::from_fn(|c| {
                    f32::from_le_bytes(row[4 * c..4 * c + 4].try_into().unwrap())
                })
            })
            .collect();
        Ok(ColorNames { rows })
    }

    /// Row index of an RGB pixel: each channel quantised to 32 levels, red
    /// fastest.
    pub fn index(r: u8, g: u8, b: u8) -> usize {
        (r / 8) as usize + 32 * (g / 8) as usize + 1024 * (b / 8) as usize
    }

    /// The 10 feature values of an RGB pixel.
    pub fn lookup(&self, r: u8, g: u8, b: u8) -> &[f32; CN_CHANNELS] {
        &self.rows[Self::index(r, g, b)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_formula_matches_the_table_readme() {
        assert_eq!(ColorNames::index(0, 0, 0), 0);
        assert_eq!(ColorNames::index(255, 0, 0), 31);
        assert_eq!(ColorNames::index(0, 255, 0), 992);
        assert_eq!(ColorNames::index(0, 0, 255), 31744);
        assert_eq!(ColorNames::index(128, 64, 32), 4368);
        assert_eq!(ColorNames::index(200, 150, 100), 12889);
        assert_eq!(ColorNames::index(255, 255, 255), 32767);
        // Quantisation: 8 grey levels share a bin.
        assert_eq!(ColorNames::index(7, 15, 23), 32 + 2048);
    }

    #[test]
    fn parses_rows_and_rejects_wrong_sizes() {
        let mut bytes = vec![0u8; CN_TABLE_BYTES];
        bytes[4 * (10 * 31 + 2)..][..4].copy_from_slice(&0.5f32.to_le_bytes());
        let t = ColorNames::from_bytes(&bytes).unwrap();
        assert_eq!(t.lookup(255, 0, 0)[2], 0.5);
        assert_eq!(
            ColorNames::from_bytes(&bytes[1..]).unwrap_err(),
            ColorNamesSizeError(CN_TABLE_BYTES - 1)
        );
    }
}
