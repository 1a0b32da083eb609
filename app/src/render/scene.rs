//! Scenes: a BVH pose as capsules and spheres, NAO in its look (`nao_look`), and the side-by-side
//! layout (human left, robot right) the studio and the `render` command draw.

use engine::motion::{Clip, Skeleton, forward_kinematics};
use engine::robot::Nao;
use engine::robot::nao::idx;
use glam::{DQuat, DVec3, Mat4, Quat, Vec3};

use super::nao_look::{NaoLook, nao_look_instances};
use super::{Ground, Instance, MeshKind, OrbitCamera, View};

/// Colours (linear RGB).
const BONE_LEFT: [f32; 4] = [0.20, 0.42, 0.78, 1.0];
const BONE_RIGHT: [f32; 4] = [0.85, 0.45, 0.18, 1.0];
const BONE_CENTER: [f32; 4] = [0.55, 0.58, 0.64, 1.0];
const JOINT: [f32; 4] = [0.18, 0.19, 0.22, 1.0];
/// Colour of a NAO link whose joint the safety layer changed.
pub const WARNING: [f32; 4] = [0.85, 0.08, 0.06, 1.0];

fn side_color(name: &str) -> [f32; 4] {
    if name.contains("Left") {
        BONE_LEFT
    } else if name.contains("Right") {
        BONE_RIGHT
    } else {
        BONE_CENTER
    }
}

/// A cylinder instance between two points.
fn segment(a: Vec3, b: Vec3, radius: f32, color: [f32; 4]) -> Option<Instance> {
    let d = b - a;
    let length = d.length();
    if length < 1e-6 {
        return None;
    }
    let rotation = Quat::from_rotation_arc(Vec3::Y, d / length);
    Some(Instance {
        mesh: MeshKind::Cylinder,
        model: Mat4::from_scale_rotation_translation(
            Vec3::new(radius, length, radius),
            rotation,
            (a + b) * 0.5,
        ),
        color,
    })
}

fn ball(center: Vec3, radius: f32, color: [f32; 4]) -> Instance {
    Instance {
        mesh: MeshKind::Sphere,
        model: Mat4::from_scale_rotation_translation(Vec3::splat(radius), Quat::IDENTITY, center),
        color,
    }
}

/// Size of a skeleton (rest-pose bounding box diagonal), for radii and framing.
fn skeleton_size(skeleton: &Skeleton) -> f32 {
    let rest = Clip::rest(skeleton.clone(), 1.0 / 30.0, 1).ok();
    let positions = rest
        .as_ref()
        .map(|c| forward_kinematics(c.skeleton(), c.frame(0).unwrap_or_default()).positions);
    let (min, max) = bounds(positions.unwrap_or_default().iter().map(|p| p.as_vec3()));
    (max - min).length().max(1e-3)
}

fn bounds(points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    )
}

/// Capsules and joint spheres of one frame of a clip (file units, Y up).
pub fn human_instances(clip: &Clip, frame: usize) -> Vec<Instance> {
    let skeleton = clip.skeleton();
    let Some(values) = clip.frame(frame.min(clip.frame_count().saturating_sub(1))) else {
        return Vec::new();
    };
    let pose = forward_kinematics(skeleton, values);
    let size = skeleton_size(skeleton);
    let (bone, joint) = (size * 0.009, size * 0.014);
    let mut out = Vec::new();
    for (j, info) in skeleton.joints().iter().enumerate() {
        let p = pose.positions[j].as_vec3();
        out.push(ball(p, joint, JOINT));
        let color = side_color(&info.name);
        if let Some(parent) = info.parent
            && let Some(s) = segment(pose.positions[parent].as_vec3(), p, bone, color)
        {
            out.push(s);
            out.push(ball(p, bone, color));
        }
        if let Some(tip) = pose.end_site(skeleton, j)
            && let Some(s) = segment(p, tip.as_vec3(), bone, color)
        {
            out.push(s);
        }
    }
    out
}

/// `render_from_nao`: NAO's X forward, Y left, Z up onto the renderer's Y-up frame in which
/// characters face +Z with their left at +X (as BVH skeletons do).
pub fn render_from_nao() -> Mat4 {
    Mat4::from_cols(
        Vec3::Z.extend(0.0),
        Vec3::X.extend(0.0),
        Vec3::Y.extend(0.0),
        glam::Vec4::W,
    )
}

fn affine(t: DVec3, r: DQuat) -> Mat4 {
    Mat4::from_rotation_translation(r.as_quat(), t.as_vec3())
}

/// NAO at upper-body angles (legs at zero) in `look`; links moved by a joint in `warned`
/// (indices in [`engine::robot::UPPER_BODY`]) are drawn in the warning colour, the whole hand
/// when LHand or RHand was changed.
pub fn nao_instances(
    nao: &Nao,
    angles: &[f64; 14],
    warned: &[usize],
    look: &NaoLook,
) -> Vec<Instance> {
    let world = nao
        .model
        .forward_kinematics(&nao.full_configuration(angles));
    let mut warned_links: Vec<usize> = Vec::new();
    for &k in warned {
        let joint = &nao.model.joints[nao.joints[k]];
        warned_links.push(joint.child);
        if k == idx::LEFT_ARM + idx::HAND || k == idx::RIGHT_ARM + idx::HAND {
            warned_links.push(joint.parent);
        }
    }
    let to_render = render_from_nao();
    let link_world: Vec<Mat4> = world
        .iter()
        .map(|w| to_render * affine(w.translation, w.rotation))
        .collect();
    let hands = (
        angles[idx::LEFT_ARM + idx::HAND] as f32,
        angles[idx::RIGHT_ARM + idx::HAND] as f32,
    );
    nao_look_instances(
        nao,
        look,
        &link_world,
        hands,
        &|l| warned_links.contains(&l),
        WARNING,
    )
}

/// The camera and ground for a set of instances, framed on the box `min..max`.
pub fn framed_view(rect: [f32; 4], instances: Vec<Instance>, min: Vec3, max: Vec3) -> View {
    let size = (max - min).length().max(1e-3);
    View {
        rect,
        camera: OrbitCamera::framing(min, max),
        ground: Ground {
            height: min.y,
            cell: nice_cell(size / 8.0),
            extent: size * 1.5,
            center: [(min.x + max.x) * 0.5, (min.z + max.z) * 0.5],
        },
        instances,
    }
}

/// A round grid cell size (1, 2 or 5 times a power of ten).
fn nice_cell(raw: f32) -> f32 {
    let p = 10f32.powf(raw.max(1e-6).log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|c| *c >= raw)
        .unwrap_or(10.0 * p)
}

/// The box a clip occupies over all its frames (for a camera that does not jump).
pub fn clip_bounds(clip: &Clip) -> (Vec3, Vec3) {
    let positions = engine::motion::clip_positions(clip);
    if positions.is_empty() {
        return (Vec3::splat(-1.0), Vec3::splat(1.0));
    }
    bounds(positions.iter().map(|p| p.as_vec3()))
}

/// NAO's box: standing at zero, arms reaching out (render frame).
pub fn nao_bounds() -> (Vec3, Vec3) {
    (Vec3::new(-0.22, -0.34, -0.15), Vec3::new(0.22, 0.27, 0.2))
}

/// The side-by-side frame: the human clip at `frame` on the left, NAO at `angles` on the right.
pub fn side_by_side(
    clip: &Clip,
    frame: usize,
    nao: &Nao,
    angles: &[f64; 14],
    warned: &[usize],
    look: &NaoLook,
) -> Vec<View> {
    let (hmin, hmax) = clip_bounds(clip);
    let (nmin, nmax) = nao_bounds();
    vec![
        framed_view(
            [0.0, 0.0, 0.5, 1.0],
            human_instances(clip, frame),
            hmin,
            hmax,
        ),
        framed_view(
            [0.5, 0.0, 0.5, 1.0],
            nao_instances(nao, angles, warned, look),
            nmin,
            nmax,
        ),
    ]
}

/// One full-frame view of NAO.
pub fn nao_view(nao: &Nao, angles: &[f64; 14], warned: &[usize], look: &NaoLook) -> Vec<View> {
    let (min, max) = nao_bounds();
    vec![framed_view(
        [0.0, 0.0, 1.0, 1.0],
        nao_instances(nao, angles, warned, look),
        min,
        max,
    )]
}

/// One full-frame view of a clip's frame.
pub fn human_view(clip: &Clip, frame: usize) -> Vec<View> {
    let (min, max) = clip_bounds(clip);
    vec![framed_view(
        [0.0, 0.0, 1.0, 1.0],
        human_instances(clip, frame),
        min,
        max,
    )]
}
