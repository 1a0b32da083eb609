//! Property: any clip the writer produces reads back identical (hierarchy, values, frame time).

use engine::motion::{Channel, Clip, Joint, Skeleton, clip_positions, parse_bvh, write_bvh};
use glam::DVec3;
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1000.0..1000.0f64,
        -1e6..1e6f64,
        Just(0.0),
        Just(-0.0),
        (-1e-3..1e-3f64),
        (-720.0..720.0f64).prop_map(|v| (v * 1e4).round() / 1e4),
    ]
}

fn vec3() -> impl Strategy<Value = DVec3> {
    (finite(), finite(), finite()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// A channel list: any subset of the six channels in any order.
fn channels() -> impl Strategy<Value = Vec<Channel>> {
    (Just(Channel::ALL.to_vec()).prop_shuffle(), 0..=6usize)
        .prop_map(|(all, n)| all.into_iter().take(n).collect())
}

fn clip() -> impl Strategy<Value = Clip> {
    (1..20usize)
        .prop_flat_map(|n| {
            (
                proptest::collection::vec(
                    (
                        any::<prop::sample::Index>(),
                        vec3(),
                        channels(),
                        proptest::option::of(vec3()),
                        any::<bool>(),
                    ),
                    n,
                ),
                0..6usize,
                prop_oneof![Just(1.0 / 30.0), Just(1.0 / 120.0), 0.001..1.0f64],
            )
        })
        .prop_flat_map(|(specs, frames, frame_time)| {
            let joints: Vec<Joint> = specs
                .into_iter()
                .enumerate()
                .map(|(i, (parent, offset, channels, end_site, root))| Joint {
                    name: format!("joint_{i}"),
                    parent: if i == 0 || root && i % 7 == 0 {
                        None
                    } else {
                        Some(parent.index(i))
                    },
                    offset,
                    channels,
                    end_site,
                })
                .collect();
            let skeleton = Skeleton::new(joints).unwrap();
            let n = skeleton.channel_count()
                * if skeleton.channel_count() == 0 {
                    0
                } else {
                    frames
                };
            (
                Just(skeleton),
                proptest::collection::vec(finite(), n),
                Just(frame_time),
            )
        })
        .prop_map(|(skeleton, values, frame_time)| Clip::new(skeleton, frame_time, values).unwrap())
}

// The generator only keeps parents before children, so its joint order need not be
// depth-first; the writer emits depth-first, so the first read may reorder joints. Compare the
// second round exactly and the first by joint name.
proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn write_read_round_trip(clip in clip()) {
        let once = parse_bvh(write_bvh(&clip).as_bytes(), "once").unwrap();
        let twice = parse_bvh(write_bvh(&once).as_bytes(), "twice").unwrap();
        prop_assert_eq!(&once, &twice);
        prop_assert_eq!(once.frame_count(), clip.frame_count());
        prop_assert_eq!(once.frame_time(), clip.frame_time());
        // Depth-first reordering must not change the pose of any named joint.
        let by_name = |c: &Clip| {
            let p = clip_positions(c);
            let n = c.skeleton().len();
            let mut named: Vec<(String, Vec<DVec3>)> = c.skeleton().joints().iter().enumerate()
                .map(|(j, joint)| (joint.name.clone(), p.iter().skip(j).step_by(n.max(1)).copied().collect()))
                .collect();
            named.sort_by(|a, b| a.0.cmp(&b.0));
            named
        };
        let (a, b) = (by_name(&clip), by_name(&once));
        for ((na, pa), (nb, pb)) in a.iter().zip(&b) {
            prop_assert_eq!(na, nb);
            for (x, y) in pa.iter().zip(pb) {
                prop_assert!((*x - *y).length() <= 1e-9 * (1.0 + x.length()), "{} {:?} {:?}", na, x, y);
            }
        }
    }
}
