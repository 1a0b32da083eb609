//! The local cross-attention window of section 3.4: motion token t attends only to the
//! condition tokens in [t - W, t + W], which keeps attention linear in length and ties each
//! frame to the speech around it.

/// Additive attention mask, `motion x condition` row-major: 0 where a motion token may attend
/// to a condition token, negative infinity where it may not. Motion and condition tokens share
/// the frame clock (condition token c is frame c).
pub fn cross_attention_mask(motion: usize, condition: usize, window: usize) -> Vec<f32> {
    let mut mask = vec![f32::NEG_INFINITY; motion * condition];
    for t in 0..motion {
        let lo = t.saturating_sub(window);
        let hi = (t + window).min(condition.saturating_sub(1));
        for c in lo..=hi {
            if c < condition {
                mask[t * condition + c] = 0.0;
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn each_token_sees_exactly_its_window(t_len in 1usize..60, c_extra in 0usize..8, w in 0usize..12) {
            let c_len = t_len + c_extra;
            let m = cross_attention_mask(t_len, c_len, w);
            for t in 0..t_len {
                for c in 0..c_len {
                    let visible = m[t * c_len + c] == 0.0;
                    prop_assert_eq!(visible, c + w >= t && c <= t + w, "t {} c {} w {}", t, c, w);
                }
            }
        }
    }
}
