//! Boxes in image pixels.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// An axis-aligned box in image pixels: top-left corner and size, 0-based
/// (the top-left pixel of the image spans [0, 1) x [0, 1)). A toolkit box
/// `x,y,w,h` (1-based, as in `groundtruth.txt`) is
/// `Rect { x: x - 1, y: y - 1, width: w, height: h }`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("ibri::RectV1"))]
#[repr(C)]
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

    /// This box, in fractions of a `width x height` frame, in pixels.
    pub fn from_fractions(self, width: usize, height: usize) -> Rect {
        let (w, h) = (width as f64, height as f64);
        Rect {
            x: self.x * w,
            y: self.y * h,
            width: self.width * w,
            height: self.height * h,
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

    /// The centre (x, y).
    pub fn centre(&self) -> [f64; 2] {
        [self.x + self.width / 2.0, self.y + self.height / 2.0]
    }

    /// Overlap with `other`: intersection over union (0 for empty boxes).
    pub fn iou(&self, other: &Rect) -> f64 {
        let (a, b) = (self, other);
        let w = ((a.x + a.width).min(b.x + b.width) - a.x.max(b.x)).max(0.0);
        let h = ((a.y + a.height).min(b.y + b.height) - a.y.max(b.y)).max(0.0);
        let inter = w * h;
        let union = a.width * a.height + b.width * b.height - inter;
        if union > 0.0 {
            inter / union
        } else {
            0.0
        }
    }

    /// Whether the box overlaps the `width x height` image at all.
    pub fn overlaps_image(&self, width: usize, height: usize) -> bool {
        self.x < width as f64
            && self.y < height as f64
            && self.x + self.width > 0.0
            && self.y + self.height > 0.0
    }

    /// Whether the box lies wholly inside the `width x height` image.
    pub fn inside_image(&self, width: usize, height: usize) -> bool {
        self.x >= 0.0
            && self.y >= 0.0
            && self.x + self.width <= width as f64
            && self.y + self.height <= height as f64
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn one_based_round_trip_and_overlap_is_consistent(
            x in -1e4f64..1e4, y in -1e4f64..1e4, w in 0.0f64..1e4, h in 0.0f64..1e4,
            iw in 1usize..5000, ih in 1usize..5000,
        ) {
            let r = Rect { x, y, width: w, height: h };
            let [a, b, c, d] = r.to_one_based();
            let back = Rect::from_one_based(a, b, c, d);
            prop_assert!((back.x - x).abs() < 1e-9 && (back.y - y).abs() < 1e-9);
            // Overlapping the image means a positive-area intersection with it.
            let ix = (x + w).min(iw as f64) - x.max(0.0);
            let iy = (y + h).min(ih as f64) - y.max(0.0);
            prop_assert_eq!(r.overlaps_image(iw, ih), ix > 0.0 && iy > 0.0);
            // Inside the image means clamping the box to it changes nothing,
            // and a box of positive area inside it overlaps it.
            let (right, bottom) = (x + w, y + h);
            let clamped = x.max(0.0) == x && y.max(0.0) == y
                && right.min(iw as f64) == right && bottom.min(ih as f64) == bottom;
            prop_assert_eq!(r.inside_image(iw, ih), clamped);
            if r.inside_image(iw, ih) && w > 0.0 && h > 0.0 {
                prop_assert!(r.overlaps_image(iw, ih));
            }
        }
    }
}
