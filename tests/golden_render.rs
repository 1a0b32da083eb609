//! Golden images of the offscreen renderer (Mesa's CPU Vulkan driver in CI): skeleton rest pose,
//! NAO at zero, NAO with raised arms, a side-by-side frame of the bundled capture, and a
//! limit-warning highlight. `UPDATE_GOLDEN=1` rewrites them.

#[path = "common/golden.rs"]
mod golden;

use app::render::{Renderer, frames::frame_views, frames::retarget_for_display, scene};
use engine::motion::{Clip, Proportions, beat_skeleton, read_bvh_file};
use engine::robot::Nao;

const SIZE: (u32, u32) = (480, 270);

fn renderer() -> Renderer {
    Renderer::new().expect("a graphics adapter (CI installs mesa-vulkan-drivers)")
}

fn sample() -> Clip {
    read_bvh_file(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/motion/mocapbank_sample.bvh"),
    )
    .unwrap()
}

#[test]
fn skeleton_rest_pose() {
    let clip = Clip::rest(beat_skeleton(Proportions::default()), 1.0 / 30.0, 1).unwrap();
    let image = renderer()
        .render(&scene::human_view(&clip, 0), SIZE.0, SIZE.1)
        .unwrap();
    golden::check("skeleton_rest", &image, golden::Tolerance::default());
}

#[test]
fn nao_zero_pose() {
    let nao = Nao::embedded().unwrap();
    let image = renderer()
        .render(&scene::nao_view(&nao, &[0.0; 14], &[]), SIZE.0, SIZE.1)
        .unwrap();
    golden::check("nao_zero", &image, golden::Tolerance::default());
}

#[test]
fn nao_arms_raised() {
    let nao = Nao::embedded().unwrap();
    let mut angles = [0.0; 14];
    angles[2] = -1.4; // LShoulderPitch: up
    angles[3] = 0.3; // LShoulderRoll: out
    angles[8] = -1.4;
    angles[9] = -0.3;
    angles[5] = -0.6; // LElbowRoll
    angles[11] = 0.6;
    let image = renderer()
        .render(&scene::nao_view(&nao, &angles, &[]), SIZE.0, SIZE.1)
        .unwrap();
    golden::check("nao_arms_raised", &image, golden::Tolerance::default());
}

#[test]
fn side_by_side_frame_of_a_real_capture() {
    let clip = sample();
    let (nao, result) = retarget_for_display(&clip, None).unwrap();
    let frame = 20;
    let views = frame_views(&clip, &nao, &result, frame);
    let image = renderer().render(&views, 640, 270).unwrap();
    golden::check(
        "side_by_side_mocapbank_20",
        &image,
        golden::Tolerance::default(),
    );
}

#[test]
fn limit_warning_highlight() {
    let nao = Nao::embedded().unwrap();
    let mut angles = [0.0; 14];
    angles[2] = 1.5;
    angles[8] = 1.5;
    // The left elbow roll and the head pitch were changed by the safety layer.
    let image = renderer()
        .render(&scene::nao_view(&nao, &angles, &[5, 1]), SIZE.0, SIZE.1)
        .unwrap();
    golden::check("nao_limit_warning", &image, golden::Tolerance::default());
    let red = image
        .pixels()
        .filter(|p| p[0] > 150 && p[1] < 60 && p[2] < 60)
        .count();
    assert!(
        red > 100,
        "the warned links must be drawn red ({red} red pixels)"
    );
}

#[test]
fn comparison_fails_on_a_changed_image() {
    let clip = Clip::rest(beat_skeleton(Proportions::default()), 1.0 / 30.0, 1).unwrap();
    let image = renderer()
        .render(&scene::human_view(&clip, 0), SIZE.0, SIZE.1)
        .unwrap();
    let mut broken = image.clone();
    for x in 100..160 {
        for y in 100..140 {
            broken.put_pixel(x, y, image::Rgba([255, 0, 0, 255]));
        }
    }
    let (share, _) = golden::difference(&image, &broken, 12);
    assert!(
        share > golden::Tolerance::default().share,
        "a 60x40 red patch must exceed the tolerance ({share})"
    );
    let (same, _) = golden::difference(&image, &image, 0);
    assert_eq!(same, 0.0);
}

#[test]
fn rendering_is_deterministic() {
    let nao = Nao::embedded().unwrap();
    let mut r = renderer();
    let a = r
        .render(&scene::nao_view(&nao, &[0.3; 14], &[]), SIZE.0, SIZE.1)
        .unwrap();
    let b = r
        .render(&scene::nao_view(&nao, &[0.3; 14], &[]), SIZE.0, SIZE.1)
        .unwrap();
    assert_eq!(a.as_raw(), b.as_raw());
}
