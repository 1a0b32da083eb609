//! Golden images of the offscreen renderer (Mesa's CPU Vulkan driver in CI): skeleton rest pose,
//! NAO at zero, NAO with raised arms, a side-by-side frame of the bundled capture, and a
//! limit-warning highlight, the hands open, and NAO drawn with meshes from a folder (a mesh
//! file the test writes). `UPDATE_GOLDEN=1` rewrites them.

#[path = "common/golden.rs"]
mod golden;

use app::render::nao_look::NaoLook;
use app::render::{Quality, Renderer, frames::frame_views, frames::retarget_for_display, scene};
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
        .render(
            &scene::nao_view(&nao, &[0.0; 14], &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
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
        .render(
            &scene::nao_view(&nao, &angles, &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
        .unwrap();
    golden::check("nao_arms_raised", &image, golden::Tolerance::default());
}

#[test]
fn side_by_side_frame_of_a_real_capture() {
    let clip = sample();
    let (nao, result) = retarget_for_display(&clip, None).unwrap();
    let frame = 20;
    let views = frame_views(&clip, &nao, &result, frame, &NaoLook::Procedural);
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
        .render(
            &scene::nao_view(&nao, &angles, &[5, 1], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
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
        .render(
            &scene::nao_view(&nao, &[0.3; 14], &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
        .unwrap();
    let b = r
        .render(
            &scene::nao_view(&nao, &[0.3; 14], &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
        .unwrap();
    assert_eq!(a.as_raw(), b.as_raw());
}

/// NAO at zero with both hands at the open fraction `open`.
fn hands(open: f64) -> image::RgbaImage {
    let nao = Nao::embedded().unwrap();
    let mut angles = [0.0; 14];
    angles[7] = open; // LHand
    angles[13] = open; // RHand
    renderer()
        .render(
            &scene::nao_view(&nao, &angles, &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
        .unwrap()
}

#[test]
fn nao_hands_open_and_close_with_lhand_and_rhand() {
    let (open, closed) = (hands(1.0), hands(0.0));
    golden::check("nao_hands_open", &open, golden::Tolerance::default());
    // Only the fingers move: a small part of the picture, but more than noise.
    let (share, _) = golden::difference(&open, &closed, 12);
    assert!(
        share > 0.001 && share < 0.05,
        "opening the hands must change the fingers only ({share} of the pixels changed)"
    );
}

/// A binary STL of the box `min..max` (file units: the official meshes' decimetres).
fn box_stl(min: [f32; 3], max: [f32; 3]) -> Vec<u8> {
    let c = |i: usize| {
        [
            if i & 1 == 0 { min[0] } else { max[0] },
            if i & 2 == 0 { min[1] } else { max[1] },
            if i & 4 == 0 { min[2] } else { max[2] },
        ]
    };
    let faces = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for f in faces {
        out.extend_from_slice(&[0u8; 12]);
        for i in f {
            for x in c(i) {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

/// A Collada file holding one quad as a `polylist` (two triangles), normals interleaved.
const CHEST_PLATE_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_geometries>
    <geometry id="Torso-mesh">
      <mesh>
        <source id="Torso-positions">
          <float_array id="Torso-positions-array" count="12">0.7 -0.9 -0.5  0.7 0.9 -0.5  0.7 0.9 1.4  0.7 -0.9 1.4</float_array>
          <technique_common><accessor source="#Torso-positions-array" count="4" stride="3"/></technique_common>
        </source>
        <source id="Torso-normals">
          <float_array id="Torso-normals-array" count="3">1 0 0</float_array>
          <technique_common><accessor source="#Torso-normals-array" count="1" stride="3"/></technique_common>
        </source>
        <vertices id="Torso-vertices"><input semantic="POSITION" source="#Torso-positions"/></vertices>
        <polylist count="1">
          <input semantic="VERTEX" source="#Torso-vertices" offset="0"/>
          <input semantic="NORMAL" source="#Torso-normals" offset="1"/>
          <vcount>4</vcount>
          <p>0 0 1 0 2 0 3 0</p>
        </polylist>
      </mesh>
    </geometry>
  </library_geometries>
</COLLADA>
"##;

#[test]
fn official_meshes_are_drawn_where_a_folder_has_them() {
    let dir = tempfile::tempdir().unwrap();
    let v40 = dir.path().join("meshes/V40");
    std::fs::create_dir_all(&v40).unwrap();
    // A square head where NAO's round one was, and a flat chest plate.
    std::fs::write(
        v40.join("HeadPitch_0.10.stl"),
        box_stl([-0.7, -0.7, 0.0], [0.7, 0.7, 1.3]),
    )
    .unwrap();
    std::fs::write(v40.join("Torso.dae"), CHEST_PLATE_DAE).unwrap();
    let nao = Nao::embedded().unwrap();
    let look = NaoLook::from_option(Some(dir.path()), &nao).unwrap();
    let NaoLook::Meshes(meshes) = &look else {
        panic!("a folder with meshes gives the mesh look")
    };
    let names: Vec<String> = meshes
        .files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["Torso.dae", "HeadPitch_0.10.stl"]);
    let views = scene::nao_view(&nao, &[0.0; 14], &[], &look);
    // A renderer that was not given the look refuses its meshes by name.
    let error = renderer().render(&views, SIZE.0, SIZE.1).unwrap_err();
    assert!(error.to_string().contains("set_nao_look"), "{error}");
    let mut r = renderer();
    r.set_nao_look(look.clone());
    let with = r.render(&views, SIZE.0, SIZE.1).unwrap();
    golden::check("nao_test_meshes", &with, golden::Tolerance::default());
    let without = renderer()
        .render(
            &scene::nao_view(&nao, &[0.0; 14], &[], &NaoLook::Procedural),
            SIZE.0,
            SIZE.1,
        )
        .unwrap();
    let (share, _) = golden::difference(&with, &without, 12);
    assert!(
        share > 0.005,
        "the meshes must replace the head and the chest ({share} of the pixels changed)"
    );
}

#[test]
fn a_folder_without_meshes_or_with_a_broken_one_is_refused_by_name() {
    let nao = Nao::embedded().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let error = NaoLook::from_option(Some(empty.path()), &nao)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains(&empty.path().display().to_string()) && error.contains("HeadPitch.dae"),
        "{error}"
    );
    let broken = tempfile::tempdir().unwrap();
    std::fs::write(
        broken.path().join("HeadYaw.stl"),
        b"solid x\nfacet nonsense\n",
    )
    .unwrap();
    let error = NaoLook::from_option(Some(broken.path()), &nao)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("HeadYaw.stl") && error.contains("STL"),
        "{error}"
    );
    let bad_index = tempfile::tempdir().unwrap();
    std::fs::write(
        bad_index.path().join("Torso.dae"),
        CHEST_PLATE_DAE.replace("<p>0 0 1 0 2 0 3 0</p>", "<p>0 0 1 0 2 0 9 0</p>"),
    )
    .unwrap();
    let error = NaoLook::from_option(Some(bad_index.path()), &nao)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("Torso.dae")
            && error.contains("position 9 of 4")
            && error.contains("line 15"),
        "{error}"
    );
}

#[test]
fn preview_quality_draws_the_same_scene_with_coarser_edges() {
    let nao = Nao::embedded().unwrap();
    let views = scene::nao_view(&nao, &[0.0; 14], &[], &NaoLook::Procedural);
    let mut r = renderer();
    assert_eq!(r.quality(), Quality::Full);
    let full = r.render(&views, SIZE.0, SIZE.1).unwrap();
    r.set_quality(Quality::Preview);
    let preview = r.render(&views, SIZE.0, SIZE.1).unwrap();
    // Only edges and facets differ: some pixels, far fewer than the figure covers.
    let (share, _) = golden::difference(&full, &preview, 12);
    assert!(share > 0.0005 && share < 0.05, "{share}");
    r.set_quality(Quality::Full);
    assert_eq!(
        r.render(&views, SIZE.0, SIZE.1).unwrap().as_raw(),
        full.as_raw()
    );
}
