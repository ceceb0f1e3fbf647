//! The fused tracker (`algorithm = "fused"`, docs/fusion.md): every expert
//! tracks every frame, and a per-frame decision picks the box to report.
//! Each expert is scored by its response quality against its own history
//! (the log of its peak-to-sidelobe ratio over that ratio's running mean:
//! the experts' ratios are not comparable, their changes are); where the
//! boxes part, by the other experts' filters evaluated on its box; and,
//! with their weights, by its distance from the fused track's
//! constant-velocity prediction and its own loss judgement. The best
//! score's box is reported (with `fusion_hold_agreed`, only where the boxes
//! part: while they agree, the first expert's); experts whose box then
//! overlaps it too little are moved onto it, so that an expert that drifted
//! tracks on from where the target is. With `fusion_follow` every expert
//! is, and all of them take the same search sample, whose features the
//! experts of one geometry compute once (their [`FeatureCache`]).

use std::sync::Arc;

use crate::expert::{row_col_centre, Expert};
use crate::{
    ColorNames, Estimate, FeatureCache, Frame, Params, Rect, StageTimes, TrackStatus, TrackerError,
};

#[derive(Debug)]
pub(crate) struct Fused {
    params: Params,
    pub(crate) experts: Vec<Expert>,
    /// One feature cache per geometry, and each expert's.
    caches: Vec<FeatureCache>,
    cache_of: Vec<usize>,
    /// Per expert: the running mean of its peak-to-sidelobe ratio, its
    /// latest estimate and score.
    baselines: Vec<f64>,
    estimates: Vec<Estimate>,
    scores: Vec<f64>,
    /// The reported box, its centre and the centre's last step.
    rect: Rect,
    centre: [f64; 2],
    velocity: [f64; 2],
}

impl Fused {
    pub(crate) fn new(
        params: &Params,
        colornames: Arc<ColorNames>,
        frame: &Frame<'_>,
        init: Rect,
    ) -> Result<Fused, TrackerError> {
        let (mut experts, mut caches, mut cache_of) =
            (Vec::<Expert>::new(), Vec::new(), Vec::new());
        for p in params.validated_experts()? {
            let mut cache = FeatureCache::default();
            let e = Expert::with_colornames(&p, colornames.clone(), frame, init, &mut cache)?;
            let shared = (0..experts.len()).find(|&j| experts[j].extraction() == e.extraction());
            cache_of.push(shared.map_or_else(
                || {
                    caches.push(cache);
                    caches.len() - 1
                },
                |j| cache_of[j],
            ));
            experts.push(e);
        }
        let count = experts.len();
        let first = experts[0].rect();
        Ok(Fused {
            params: params.clone(),
            experts,
            caches,
            cache_of,
            baselines: vec![0.0; count],
            estimates: Vec::with_capacity(count),
            scores: Vec::with_capacity(count),
            rect: first,
            centre: row_col_centre(&first),
            velocity: [0.0; 2],
        })
    }

    /// Gives every expert a feature cache of its own (the tests' reference
    /// for what sharing them must not change).
    #[cfg(test)]
    pub(crate) fn unshare(&mut self) {
        self.cache_of = (0..self.experts.len()).collect();
        self.caches
            .resize_with(self.experts.len(), FeatureCache::default);
    }

    pub(crate) fn params(&self) -> &Params {
        &self.params
    }

    pub(crate) fn rect(&self) -> Rect {
        self.rect
    }

    pub(crate) fn update(&mut self, frame: &Frame<'_>) -> Estimate {
        let p = &self.params;
        self.estimates.clear();
        for cache in &mut self.caches {
            cache.start_frame();
        }
        for (e, &c) in self.experts.iter_mut().zip(&self.cache_of) {
            self.estimates.push(e.update(frame, &mut self.caches[c]));
        }
        let predicted = [
            self.centre[0] + self.velocity[0],
            self.centre[1] + self.velocity[1],
        ];
        let size = (self.rect.width * self.rect.height).sqrt().max(1.0);
        self.scores.clear();
        for (i, (e, baseline)) in self.estimates.iter().zip(&mut self.baselines).enumerate() {
            let psr = (e.confidence as f64).max(1e-3);
            if *baseline == 0.0 {
                *baseline = psr;
            }
            let c = row_col_centre(&e.rect);
            let distance = (c[0] - predicted[0]).hypot(c[1] - predicted[1]) / size;
            // The expert's own loss detector: 0 tracking, 1 uncertain.
            let doubt = (e.status as u8 - TrackStatus::Tracking as u8) as f64;
            let mut score = (psr / *baseline).ln()
                - p.fusion_motion_weight * distance
                - p.fusion_status_weight * doubt;
            if i == 0 {
                score += p.fusion_bias;
            }
            if e.status == TrackStatus::Lost || !score.is_finite() {
                score = f64::NEG_INFINITY;
            }
            self.scores.push(score);
            *baseline += p.fusion_rate * (psr - *baseline);
        }
        // Where the boxes part, each is also judged by the other experts'
        // filters evaluated on it, against their own baselines.
        let count = self.experts.len();
        // The probes' time counts as the frame's features and detection.
        let mut times = StageTimes::default();
        let parted = (0..count).any(|i| {
            (0..i).any(|j| self.estimates[i].rect.iou(&self.estimates[j].rect) < p.fusion_agree_iou)
        });
        if parted && p.fusion_cross_weight > 0.0 {
            for i in 0..count {
                let rect = self.estimates[i].rect;
                let mut support = 0.0;
                for j in (0..count).filter(|&j| j != i) {
                    let cache = &mut self.caches[self.cache_of[j]];
                    let psr = self.experts[j].probe(frame, cache, &rect, &mut times);
                    let psr = (psr as f64).max(1e-3);
                    support += (psr / self.baselines[j]).ln();
                }
                self.scores[i] += p.fusion_cross_weight * support / (count - 1) as f64;
            }
        }
        let mut chosen = 0;
        if parted || !p.fusion_hold_agreed || self.scores[0] == f64::NEG_INFINITY {
            for (i, &score) in self.scores.iter().enumerate() {
                if score > self.scores[chosen] {
                    chosen = i;
                }
            }
        }
        let pick = self.estimates[chosen];
        // Agreement is evidence: the status is the best among the experts
        // that agree with the chosen box.
        let mut status = pick.status;
        let mut searched = 0;
        let csf = self.experts[chosen].csf;
        for (i, (e, expert)) in self.estimates.iter().zip(&mut self.experts).enumerate() {
            times += e.times;
            searched += e.searched;
            let agrees = e.rect.iou(&pick.rect) >= p.fusion_agree_iou;
            // Tracking, uncertain, lost: the lower, the better.
            if agrees && (e.status as u8) < (status as u8) {
                status = e.status;
            }
            if i != chosen && p.fusion_follow {
                expert.follow(&pick.rect, csf);
            } else if !agrees {
                expert.recentre(&pick.rect);
            }
        }
        let c = row_col_centre(&pick.rect);
        self.velocity = [c[0] - self.centre[0], c[1] - self.centre[1]];
        (self.centre, self.rect) = (c, pick.rect);
        Estimate {
            status,
            searched,
            times,
            ..pick
        }
    }
}
