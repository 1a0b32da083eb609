//! Property: whatever else holds (trends, confidence, expert disagreement, history),
//! slow_down wins whenever smoothed arousal is high and smoothed valence negative.

use engine::acts::TeachingAct;
use engine::policy::{AffectSample, AffectState, Policy, Thresholds, decide};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn slow_down_wins_when_arousal_is_high_and_valence_negative(
        v in -1.0..-0.1100001f64,
        a in 0.4200001..1.0f64,
        dv in -1.0..1.0f64,
        da in -1.0..1.0f64,
        confidence in 0.0..1.0f64,
        disagreement in 0.0..2.0f64,
        drifting in 0usize..10,
    ) {
        let s = AffectState { valence: v, arousal: a, valence_trend: dv, arousal_trend: da, confidence, disagreement, drifting };
        prop_assert_eq!(decide(&Thresholds::default(), &s).act, TeachingAct::SlowDown);
    }

    #[test]
    fn a_sustained_agitated_negative_learner_gets_slow_down(
        history in proptest::collection::vec((-1.0..1.0f64, 0.0..1.0f64), 0..6),
        confidence in 0.0..1.0f64,
    ) {
        let mut policy = Policy::new(Thresholds::default());
        for (v, a) in history {
            policy.step(AffectSample::new(v, a));
        }
        // Enough strongly negative, highly aroused sentences drive the smoothed state there.
        let mut last = None;
        for _ in 0..20 {
            last = Some(policy.step(AffectSample { valence: -0.9, arousal: 0.95, confidence, disagreement: 0.0 }));
        }
        let d = last.unwrap();
        prop_assert!(d.state.valence < -0.11 && d.state.arousal > 0.42);
        prop_assert_eq!(d.act, TeachingAct::SlowDown);
    }
}
