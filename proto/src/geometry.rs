//! Boxes in image pixels.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// An axis-aligned box in image pixels: top-left corner and size, 0-based
/// (the top-left pixel of the image spans [0, 1) x [0, 1)). A toolkit box
/// `x,y,w,h` (1-based, as in `groundtruth.txt`) is
/// `Rect { x: x - 1, y: y - 1, width: w, height: h }`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, ZeroCopySend)]
#[repr(C)]
#[type_name("ibri::RectV1")]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub width: f64,
    pub height: f64,
}

impl Rect {
    /// From a 1-based toolkit box.
    pub fn from_one_based(x: f64, y: f64, width: f64, height: f64) -> Rect {
        Rect {
            x: x - 1.0,
            y: y - 1.0,
            width,
            height,
        }
    }

    /// As a 1-based toolkit box `[x, y, w, h]`.
    pub fn to_one_based(self) -> [f64; 4] {
        [self.x + 1.0, self.y + 1.0, self.width, self.height]
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite()
            && self.y.is_finite()
            && self.width.is_finite()
            && self.height.is_finite()
    }

    /// Whether the box overlaps the `width x height` image at all.
    pub fn overlaps_image(&self, width: usize, height: usize) -> bool {
        self.x < width as f64
            && self.y < height as f64
            && self.x + self.width > 0.0
            && self.y + self.height > 0.0
    }
}
