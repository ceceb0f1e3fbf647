//! The feature maps of a frame's latest samples, by where they were taken.
//! Experts of one geometry that sample the same patch of the same frame (the
//! fused tracker's, docs/fusion.md) compute its features once. Caller-owned
//! like the transforms' scratch: a tracker lends it to its experts on every
//! call, and nothing in it is allocated after the first frame.

/// Where a sample was taken: its centre (1-based row, col) and the side of
/// the raw patch read from the frame. Within one frame and one geometry,
/// equal keys mean equal feature maps.
pub(crate) type SampleKey = ([i64; 2], usize);

/// Two slots: a frame's search sample and training sample, so that a second
/// expert still finds the first one's search sample after its training.
#[derive(Debug, Default)]
pub(crate) struct FeatureCache {
    slots: [(Option<SampleKey>, Vec<f32>); 2],
    /// The slot the next miss overwrites.
    next: usize,
}

impl FeatureCache {
    /// Forgets every sample: the next calls read a new frame.
    pub(crate) fn start_frame(&mut self) {
        for slot in &mut self.slots {
            slot.0 = None;
        }
    }

    /// The feature maps (`len` values: channels x n x n) taken at `key` in
    /// this frame, computed by `compute` into the oldest slot unless they are
    /// held already.
    pub(crate) fn get_or_compute(
        &mut self,
        key: SampleKey,
        len: usize,
        compute: impl FnOnce(&mut [f32]),
    ) -> &[f32] {
        let i = match self.slots.iter().position(|s| s.0 == Some(key)) {
            Some(i) => i,
            None => {
                let i = self.next;
                self.next = 1 - i;
                let slot = &mut self.slots[i];
                // Allocates on the first frame only: one cache serves one
                // geometry.
                slot.1.resize(len, 0.0);
                compute(&mut slot.1);
                slot.0 = Some(key);
                i
            }
        };
        &self.slots[i].1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_is_computed_once_per_frame_and_two_are_held() {
        let mut cache = FeatureCache::default();
        let computed = std::cell::Cell::new(0);
        let get = |cache: &mut FeatureCache, key: SampleKey, v: f32| {
            cache
                .get_or_compute(key, 3, |m| {
                    computed.set(computed.get() + 1);
                    m.fill(v);
                })
                .to_vec()
        };
        let (a, b, c) = (([5, 5], 40), ([6, 5], 40), ([5, 5], 41));
        assert_eq!(get(&mut cache, a, 1.0), [1.0; 3]);
        assert_eq!(get(&mut cache, b, 2.0), [2.0; 3]);
        // Held: not computed again.
        assert_eq!(get(&mut cache, a, 9.0), [1.0; 3]);
        assert_eq!(get(&mut cache, b, 9.0), [2.0; 3]);
        // A third key replaces the oldest computed one (a).
        assert_eq!(get(&mut cache, c, 3.0), [3.0; 3]);
        assert_eq!(get(&mut cache, b, 9.0), [2.0; 3]);
        assert_eq!(get(&mut cache, a, 4.0), [4.0; 3]);
        // A new frame holds nothing.
        cache.start_frame();
        assert_eq!(get(&mut cache, a, 5.0), [5.0; 3]);
        assert_eq!(computed.get(), 5);
    }
}
