//! How NAO is drawn: a procedural NAO with its shapes (round head with two eyes and ear
//! speakers, a rounded chest shell, rounded limbs, three-fingered hands that open and close with
//! LHand/RHand) placed in the URDF's link frames and sized from NAO H25's published dimensions,
//! or, where the user has them, the official meshes of the ROS `nao_meshes` package.
//!
//! The official URDF names each link's visual mesh after the joint that moves the link
//! (`HeadPitch.dae` on `Head`, `LShoulderRoll.dae` on `LBicep`, `Torso.dae` on the torso), at
//! a scale of 0.1 with an identity origin; [`NaoMeshes::load`] follows that rule. The visual
//! meshes are Collada (`.dae`), the collision meshes beside them STL (`_0.10.stl`); both are
//! read. Nothing is downloaded.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat4, Quat, Vec3};

use super::mesh::{MeshData, Vertex};
use super::{Instance, MeshKind};

/// NAO's white shell (linear RGB).
pub const SHELL: [f32; 4] = [0.90, 0.90, 0.92, 1.0];
/// NAO's grey joints, face and ear speakers.
pub const GREY: [f32; 4] = [0.45, 0.47, 0.52, 1.0];
/// The eyes' dark centre.
const PUPIL: [f32; 4] = [0.06, 0.07, 0.10, 1.0];
/// The eyes' LED ring.
const EYE_RING: [f32; 4] = [0.35, 0.62, 0.95, 1.0];

/// The scale the official URDF applies to every `nao_meshes` file.
pub const MESH_SCALE: f32 = 0.1;

/// Errors of loading the official meshes.
#[derive(Debug, thiserror::Error)]
pub enum LookError {
    /// No mesh file for any link in the folder.
    #[error(
        "{dir}: no NAO mesh found (looked in the folder, meshes/V40/ and V40/ for files named after NAO's joints, such as HeadPitch.dae or HeadPitch_0.10.stl, as the ROS nao_meshes package installs them)"
    )]
    NoMeshes {
        /// The folder given.
        dir: PathBuf,
    },
    /// A mesh file that cannot be read or parsed.
    #[error("{file}: {message}")]
    Mesh {
        /// The file.
        file: PathBuf,
        /// What is wrong, with the line where known.
        message: String,
    },
}

/// How NAO is drawn.
#[derive(Debug, Clone, Default)]
pub enum NaoLook {
    /// NAO's shapes from primitives (the default; needs no files).
    #[default]
    Procedural,
    /// The official meshes where the folder has them, the procedural shapes elsewhere.
    Meshes(Arc<NaoMeshes>),
}

impl NaoLook {
    /// The look for an optional `--nao-meshes` folder.
    pub fn from_option(dir: Option<&Path>, nao: &engine::robot::Nao) -> Result<NaoLook, LookError> {
        Ok(match dir {
            Some(d) => NaoLook::Meshes(Arc::new(NaoMeshes::load(d, nao)?)),
            None => NaoLook::Procedural,
        })
    }

    /// The meshes the renderer must hold before drawing this look (none when procedural).
    pub fn meshes(&self) -> &[MeshData] {
        match self {
            NaoLook::Procedural => &[],
            NaoLook::Meshes(m) => &m.meshes,
        }
    }

    /// The custom mesh drawn for link `link`, if any.
    fn mesh_of(&self, link: &str) -> Option<MeshKind> {
        match self {
            NaoLook::Procedural => None,
            NaoLook::Meshes(m) => m
                .links
                .iter()
                .find(|(name, _)| name == link)
                .map(|&(_, k)| MeshKind::Custom(k)),
        }
    }
}

/// The official meshes found for NAO's links, in metres in each link's frame.
#[derive(Debug, Clone)]
pub struct NaoMeshes {
    /// Link name and index into `meshes`.
    links: Vec<(String, u16)>,
    /// The meshes, scaled to metres.
    meshes: Vec<MeshData>,
    /// The file each mesh came from, in `meshes` order.
    pub files: Vec<PathBuf>,
}

impl NaoMeshes {
    /// Reads the mesh of every link of `nao` that `dir` has: `JOINT.dae`, else
    /// `JOINT_0.10.stl`, else `JOINT.stl`, where JOINT moves the link (`Torso` for the torso),
    /// in `dir`, `dir/meshes/V40` or `dir/V40`. An error when no link has one, or when a file
    /// found cannot be parsed.
    pub fn load(dir: &Path, nao: &engine::robot::Nao) -> Result<NaoMeshes, LookError> {
        let folders = [dir.to_path_buf(), dir.join("meshes/V40"), dir.join("V40")];
        let mut out = NaoMeshes {
            links: Vec::new(),
            meshes: Vec::new(),
            files: Vec::new(),
        };
        for link in &nao.model.links {
            let Some(stem) = mesh_stem(nao, &link.name) else {
                continue;
            };
            let names = [
                format!("{stem}.dae"),
                format!("{stem}_0.10.stl"),
                format!("{stem}.stl"),
            ];
            let Some(file) = folders
                .iter()
                .flat_map(|f| names.iter().map(move |n| f.join(n)))
                .find(|p| p.is_file())
            else {
                continue;
            };
            let mut mesh = read_mesh_file(&file)?;
            for v in &mut mesh.vertices {
                v.position = v.position.map(|c| c * MESH_SCALE);
            }
            out.links.push((link.name.clone(), out.meshes.len() as u16));
            out.meshes.push(mesh);
            out.files.push(file);
        }
        if out.meshes.is_empty() {
            return Err(LookError::NoMeshes {
                dir: dir.to_path_buf(),
            });
        }
        Ok(out)
    }
}

/// The stem of a link's official mesh file: the name of the joint whose child it is, or
/// `Torso` for the torso. `None` for the root.
fn mesh_stem(nao: &engine::robot::Nao, link: &str) -> Option<String> {
    if link == "torso" {
        return Some("Torso".into());
    }
    let l = nao.model.links.iter().position(|k| k.name == link)?;
    nao.model
        .joints
        .iter()
        .find(|j| j.child == l && j.kind != engine::robot::JointKind::Fixed)
        .map(|j| j.name.clone())
}

/// Reads a `.dae` or `.stl` file into a triangle mesh with face normals.
pub fn read_mesh_file(path: &Path) -> Result<MeshData, LookError> {
    let bad = |message: String| LookError::Mesh {
        file: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let triangles = match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("stl") => stl_triangles(&bytes).map_err(bad)?,
        Some(e) if e.eq_ignore_ascii_case("dae") => {
            let text = std::str::from_utf8(&bytes)
                .map_err(|e| bad(format!("not UTF-8 text, as Collada is: {e}")))?;
            collada_triangles(text).map_err(bad)?
        }
        _ => return Err(bad("expected a .dae (Collada) or .stl file".into())),
    };
    if triangles.is_empty() {
        return Err(bad("it holds no triangles".into()));
    }
    if triangles.iter().flatten().flatten().any(|c| !c.is_finite()) {
        return Err(bad("a vertex coordinate is not a finite number".into()));
    }
    Ok(flat_shaded(&triangles))
}

/// The triangles of a binary or ASCII STL file.
fn stl_triangles(bytes: &[u8]) -> Result<Vec<[[f32; 3]; 3]>, String> {
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| format!("not a readable STL file: {e}"))?;
    mesh.faces
        .iter()
        .map(|f| {
            let mut t = [[0.0; 3]; 3];
            for (corner, &i) in t.iter_mut().zip(&f.vertices) {
                let v = mesh
                    .vertices
                    .get(i)
                    .ok_or_else(|| format!("a face names vertex {i} of {}", mesh.vertices.len()))?;
                *corner = [v[0], v[1], v[2]];
            }
            Ok(t)
        })
        .collect()
}

/// One Collada primitive (`triangles`, `polylist` or `polygons`) being read.
#[derive(Default)]
struct Primitive {
    /// (offset, source id) of the VERTEX input.
    vertex: Option<(usize, String)>,
    /// Largest input offset + 1: the number of indices per corner.
    stride: usize,
    /// Corners per polygon (`polylist`'s `vcount`, or one entry per `polygons` `p`); empty
    /// for `triangles`, whose corners come in threes.
    vcount: Vec<usize>,
    /// Which element it is.
    kind: PrimitiveKind,
    /// The indices of every corner, `stride` a corner.
    p: Vec<usize>,
    /// The line of its start tag, for errors.
    line: usize,
}

/// The three Collada elements that hold polygons.
#[derive(Default, Clone, Copy, PartialEq)]
enum PrimitiveKind {
    #[default]
    Triangles,
    Polylist,
    Polygons,
}

/// What a Collada reader has gathered so far: the float arrays and their strides by source
/// id, the position source of each `vertices` element, the elements it is inside, and the
/// triangles of the primitives already closed.
#[derive(Default)]
struct Collada {
    arrays: HashMap<String, (Vec<f32>, usize)>,
    vertices: HashMap<String, String>,
    source: Option<String>,
    in_vertices: Option<String>,
    primitive: Option<Primitive>,
    reading: Option<&'static str>,
    triangles: Vec<[[f32; 3]; 3]>,
}

impl Collada {
    /// A start (or empty) tag at `line`.
    fn start(&mut self, e: &quick_xml::events::BytesStart<'_>, line: usize) -> Result<(), String> {
        let attr = |name: &str| {
            e.try_get_attribute(name)
                .ok()
                .flatten()
                .map(|a| String::from_utf8_lossy(&a.value).into_owned())
        };
        match e.name().as_ref() {
            b"source" => self.source = attr("id"),
            b"float_array" => self.reading = Some("float_array"),
            b"vcount" => self.reading = Some("vcount"),
            b"p" => self.reading = Some("p"),
            b"accessor" => {
                if let (Some(s), Some(stride)) = (&self.source, attr("stride")) {
                    let stride = stride.parse().map_err(|_| {
                        format!("line {line}: accessor stride {stride:?} is not a count")
                    })?;
                    self.arrays.entry(s.clone()).or_insert((Vec::new(), 3)).1 = stride;
                }
            }
            b"vertices" => self.in_vertices = attr("id"),
            b"triangles" | b"polylist" | b"polygons" => {
                let kind = match e.name().as_ref() {
                    b"triangles" => PrimitiveKind::Triangles,
                    b"polylist" => PrimitiveKind::Polylist,
                    _ => PrimitiveKind::Polygons,
                };
                self.primitive = Some(Primitive {
                    kind,
                    line,
                    ..Default::default()
                })
            }
            b"input" => {
                let semantic = attr("semantic").unwrap_or_default();
                let target = attr("source").unwrap_or_default();
                let target = target.trim_start_matches('#').to_string();
                if let Some(v) = &self.in_vertices {
                    if semantic == "POSITION" {
                        self.vertices.insert(v.clone(), target);
                    }
                } else if let Some(p) = self.primitive.as_mut() {
                    let offset: usize =
                        attr("offset").unwrap_or_default().parse().map_err(|_| {
                            format!("line {line}: a primitive's <input> needs an offset")
                        })?;
                    p.stride = p.stride.max(offset + 1);
                    if semantic == "VERTEX" {
                        p.vertex = Some((offset, target));
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The text of the element being read (a float array, a vcount or a p), at `line`.
    fn text(&mut self, body: &str, line: usize) -> Result<(), String> {
        let Some(what) = self.reading else {
            return Ok(());
        };
        let numbers = body.split_whitespace();
        if what == "float_array" {
            let values = numbers
                .map(|v| v.parse::<f32>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| format!("line {line}: float_array: {e}"))?;
            if let Some(s) = &self.source {
                self.arrays.entry(s.clone()).or_insert((Vec::new(), 3)).0 = values;
            }
            return Ok(());
        }
        let values = numbers
            .map(|v| v.parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("line {line}: <{what}>: {e}"))?;
        if let Some(p) = self.primitive.as_mut() {
            if what == "vcount" {
                p.vcount.extend(values);
            } else {
                if p.kind == PrimitiveKind::Polygons {
                    p.vcount.push(values.len() / p.stride.max(1));
                }
                p.p.extend(values);
            }
        }
        Ok(())
    }

    /// An end tag.
    fn end(&mut self, name: &[u8]) -> Result<(), String> {
        match name {
            b"float_array" | b"vcount" | b"p" => self.reading = None,
            b"source" => self.source = None,
            b"vertices" => self.in_vertices = None,
            b"triangles" | b"polylist" | b"polygons" => {
                if let Some(p) = self.primitive.take() {
                    triangulate(&p, &self.arrays, &self.vertices, &mut self.triangles)
                        .map_err(|m| format!("the primitive at line {}: {m}", p.line))?;
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// The triangles of every mesh of a Collada document's `library_geometries`, in the file's
/// units (node transforms are not applied: `nao_meshes` places its meshes in the link frame).
fn collada_triangles(text: &str) -> Result<Vec<[[f32; 3]; 3]>, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut collada = Collada::default();
    loop {
        let at = (reader.buffer_position() as usize).min(text.len());
        let line = text.as_bytes()[..at]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        let event = reader
            .read_event()
            .map_err(|e| format!("line {line}: malformed XML: {e}"))?;
        match event {
            Event::Start(e) | Event::Empty(e) => collada.start(&e, line)?,
            Event::Text(t) => {
                let body = t
                    .xml_content(quick_xml::XmlVersion::Implicit1_0)
                    .map_err(|e| format!("line {line}: {e}"))?;
                collada.text(&body, line)?;
            }
            Event::End(e) => collada.end(e.name().as_ref())?,
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(collada.triangles)
}

/// Appends the triangles of one primitive, fanning each polygon from its first corner.
fn triangulate(
    p: &Primitive,
    arrays: &HashMap<String, (Vec<f32>, usize)>,
    vertices: &HashMap<String, String>,
    out: &mut Vec<[[f32; 3]; 3]>,
) -> Result<(), String> {
    let (offset, target) = p.vertex.as_ref().ok_or("a primitive has no VERTEX input")?;
    let positions_id = vertices.get(target).unwrap_or(target);
    let (positions, stride) = arrays
        .get(positions_id)
        .ok_or_else(|| format!("no float_array for the positions source #{positions_id}"))?;
    let stride = (*stride).max(3);
    let corner = |k: usize| -> Result<[f32; 3], String> {
        let i =
            *p.p.get(k * p.stride + offset)
                .ok_or_else(|| format!("<p> ends before corner {k}"))?;
        positions
            .get(i * stride..i * stride + 3)
            .map(|v| [v[0], v[1], v[2]])
            .ok_or_else(|| {
                format!(
                    "corner {k} names position {i} of {}",
                    positions.len() / stride
                )
            })
    };
    let counts: Vec<usize> = if p.kind == PrimitiveKind::Triangles {
        vec![3; p.p.len() / p.stride.max(1) / 3]
    } else {
        p.vcount.clone()
    };
    let mut first = 0;
    for n in counts {
        for k in 1..n.saturating_sub(1) {
            out.push([corner(first)?, corner(first + k)?, corner(first + k + 1)?]);
        }
        first += n;
    }
    Ok(())
}

/// A triangle list with one normal per face (meshes from CAD tools rarely share normals).
fn flat_shaded(triangles: &[[[f32; 3]; 3]]) -> MeshData {
    let mut m = MeshData::default();
    for t in triangles {
        let [a, b, c] = t.map(Vec3::from);
        let normal = (b - a).cross(c - a).normalize_or_zero().to_array();
        for corner in t {
            m.indices.push(m.vertices.len() as u32);
            m.vertices.push(Vertex {
                position: *corner,
                normal,
            });
        }
    }
    m
}

/// One procedural shape in a link's frame (NAO's axes: X forward, Y left, Z up; metres).
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// An ellipsoid: centre and semi-axes.
    Ellipsoid(Vec3, Vec3),
    /// A capsule between two points.
    Capsule(Vec3, Vec3, f32),
    /// A disc: centre, axis (unit), radius and thickness.
    Disc(Vec3, Vec3, f32, f32),
}

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// The procedural shapes of a NAO link, for the left side (`y` is mirrored for the right) or
/// the middle; `None` for a link NAO does not have (another robot's URDF). `hands` are the
/// (left, right) hands' open fractions (0 closed, 1 open).
fn link_shapes(link: &str, hands: (f32, f32)) -> Option<Vec<(Shape, [f32; 4])>> {
    use Shape::*;
    let (side, open) = if link.starts_with('R') || link.starts_with("r_") {
        (-1.0, hands.1)
    } else {
        (1.0, hands.0)
    };
    let m = |p: Vec3| v(p.x, p.y * side, p.z);
    let base = link
        .trim_start_matches(['L', 'R'])
        .trim_start_matches(['l', 'r']);
    let shapes: Vec<(Shape, [f32; 4])> = match (link, base) {
        ("torso", _) => vec![
            (
                Ellipsoid(v(-0.008, 0.0, 0.058), v(0.055, 0.080, 0.072)),
                SHELL,
            ),
            (Disc(v(0.045, 0.0, 0.062), Vec3::X, 0.016, 0.012), GREY),
            (
                Ellipsoid(v(-0.010, 0.0, -0.012), v(0.046, 0.060, 0.040)),
                GREY,
            ),
            (
                Ellipsoid(v(-0.012, 0.0, -0.062), v(0.052, 0.074, 0.036)),
                SHELL,
            ),
        ],
        ("Neck", _) => vec![(Capsule(v(0.0, 0.0, -0.02), v(0.0, 0.0, 0.0), 0.02), GREY)],
        ("Head", _) => head_shapes(),
        (_, "Shoulder") => vec![
            (Ellipsoid(Vec3::ZERO, Vec3::splat(0.024)), GREY),
            (
                Ellipsoid(m(v(0.0, 0.014, 0.0)), v(0.034, 0.030, 0.036)),
                SHELL,
            ),
        ],
        (_, "Bicep") => vec![(
            Capsule(m(v(0.025, 0.008, 0.0)), m(v(0.092, 0.014, 0.0)), 0.025),
            SHELL,
        )],
        (_, "Elbow") => vec![(Ellipsoid(Vec3::ZERO, Vec3::splat(0.021)), GREY)],
        (_, "ForeArm") => vec![(
            Capsule(v(0.012, 0.0, 0.0), v(0.048, 0.0, 0.0), 0.022),
            SHELL,
        )],
        (_, "_wrist") => hand_shapes(open, side),
        (_, "Hip") => vec![(Ellipsoid(Vec3::ZERO, Vec3::splat(0.026)), GREY)],
        (_, "Thigh") => vec![(
            Capsule(v(0.0, 0.0, -0.018), v(0.0, 0.0, -0.082), 0.034),
            SHELL,
        )],
        (_, "Tibia") => vec![
            (Ellipsoid(Vec3::ZERO, Vec3::splat(0.027)), GREY),
            (
                Capsule(v(0.004, 0.0, -0.018), v(0.0, 0.0, -0.086), 0.031),
                SHELL,
            ),
        ],
        (_, "AnklePitch") => vec![(Ellipsoid(Vec3::ZERO, Vec3::splat(0.021)), GREY)],
        (_, "_ankle") => vec![
            (
                Ellipsoid(v(0.02, 0.0, -0.026), v(0.078, 0.044, 0.019)),
                SHELL,
            ),
            (
                Ellipsoid(v(0.02, 0.0, -0.040), v(0.082, 0.047, 0.007)),
                GREY,
            ),
        ],
        (_, "Pelvis" | "_gripper") | ("base_link", _) => Vec::new(),
        _ => return None,
    };
    Some(shapes)
}

/// NAO's round head on the Head link's frame (the neck joint): the shell, the grey face, two
/// round eyes with their LED rings between the cameras, the ear speakers.
fn head_shapes() -> Vec<(Shape, [f32; 4])> {
    use Shape::*;
    let mut out = vec![
        (
            Ellipsoid(v(-0.004, 0.0, 0.060), v(0.062, 0.066, 0.063)),
            SHELL,
        ),
        (
            Ellipsoid(v(0.030, 0.0, 0.045), v(0.036, 0.052, 0.030)),
            GREY,
        ),
    ];
    for y in [0.027, -0.027] {
        out.push((
            Ellipsoid(v(0.055, y, 0.047), v(0.008, 0.017, 0.017)),
            EYE_RING,
        ));
        out.push((Ellipsoid(v(0.058, y, 0.047), v(0.008, 0.010, 0.010)), PUPIL));
        out.push((
            Disc(v(-0.006, y * 2.45, 0.052), Vec3::Y, 0.026, 0.012),
            GREY,
        ));
    }
    out
}

/// A three-fingered hand on the wrist's frame: the palm, two fingers and a thumb that curl in
/// as the hand closes.
fn hand_shapes(open: f32, side: f32) -> Vec<(Shape, [f32; 4])> {
    use Shape::*;
    let open = open.clamp(0.0, 1.0);
    let curl = (1.0 - open) * 1.5;
    let finger = |base: Vec3, length: f32, bend: f32| {
        let d = v(bend.cos(), 0.0, -bend.sin());
        Capsule(base, base + d * length, 0.0075)
    };
    vec![
        (Ellipsoid(v(0.005, 0.0, 0.0), Vec3::splat(0.019)), GREY),
        (
            Ellipsoid(v(0.038, 0.0, -0.008), v(0.028, 0.022, 0.015)),
            SHELL,
        ),
        (finger(v(0.062, 0.011 * side, -0.010), 0.032, curl), GREY),
        (finger(v(0.062, -0.011 * side, -0.010), 0.032, curl), GREY),
        (
            finger(v(0.040, 0.0, -0.022), 0.026, 1.2 - open * 0.9 + curl * 0.5),
            GREY,
        ),
    ]
}

/// The instances of one shape, given the link's render-space transform.
fn shape_instances(shape: Shape, color: [f32; 4], link_world: Mat4, out: &mut Vec<Instance>) {
    let push = |out: &mut Vec<Instance>, mesh, local: Mat4| {
        out.push(Instance {
            mesh,
            model: link_world * local,
            color,
        })
    };
    match shape {
        Shape::Ellipsoid(c, semi) => push(
            out,
            MeshKind::Sphere,
            Mat4::from_scale_rotation_translation(semi, Quat::IDENTITY, c),
        ),
        Shape::Capsule(a, b, r) => {
            for end in [a, b] {
                push(
                    out,
                    MeshKind::Sphere,
                    Mat4::from_scale_rotation_translation(Vec3::splat(r), Quat::IDENTITY, end),
                );
            }
            let d = b - a;
            if d.length() > 1e-6 {
                let rotation = Quat::from_rotation_arc(Vec3::Y, d.normalize());
                push(
                    out,
                    MeshKind::Cylinder,
                    Mat4::from_scale_rotation_translation(
                        v(r, d.length(), r),
                        rotation,
                        (a + b) * 0.5,
                    ),
                );
            }
        }
        Shape::Disc(c, axis, r, thickness) => push(
            out,
            MeshKind::Cylinder,
            Mat4::from_scale_rotation_translation(
                v(r, thickness, r),
                Quat::from_rotation_arc(Vec3::Y, axis),
                c,
            ),
        ),
    }
}

/// NAO drawn in `look` for the link transforms `link_world` (render space, one per link of
/// `nao.model.links`): each link's mesh where the look has one, its procedural shapes
/// otherwise, the hands' fingers always (they show LHand/RHand's opening, `hands` = (left,
/// right) open fractions). `warned_link(l)` says whether link `l` is drawn in `warning`.
pub fn nao_look_instances(
    nao: &engine::robot::Nao,
    look: &NaoLook,
    link_world: &[Mat4],
    hands: (f32, f32),
    warned_link: &dyn Fn(usize) -> bool,
    warning: [f32; 4],
) -> Vec<Instance> {
    let mut out = Vec::new();
    for (l, link) in nao.model.links.iter().enumerate() {
        let world = link_world[l];
        let tint = |c: [f32; 4]| if warned_link(l) { warning } else { c };
        let Some(shapes) = link_shapes(&link.name, hands) else {
            urdf_visual_instances(link, world, &tint, &mut out);
            continue;
        };
        if let Some(mesh) = look.mesh_of(&link.name) {
            out.push(Instance {
                mesh,
                model: world,
                color: tint(SHELL),
            });
            // A mesh replaces the link's shell; the wrist keeps its fingers.
            if link.name.ends_with("_wrist") {
                for (shape, color) in shapes.into_iter().skip(2) {
                    shape_instances(shape, tint(color), world, &mut out);
                }
            }
            continue;
        }
        for (shape, color) in shapes {
            shape_instances(shape, tint(color), world, &mut out);
        }
    }
    out
}

/// A link's URDF visual primitives (for a robot that is not NAO), white unless the URDF gives
/// a colour.
fn urdf_visual_instances(
    link: &engine::robot::model::Link,
    world: Mat4,
    tint: &dyn Fn([f32; 4]) -> [f32; 4],
    out: &mut Vec<Instance>,
) {
    use engine::robot::Shape as Urdf;
    for visual in &link.visuals {
        let local = Mat4::from_rotation_translation(
            visual.rotation.as_quat(),
            visual.translation.as_vec3(),
        );
        let (mesh, scale, align) = match visual.shape {
            Urdf::Box(s) => (MeshKind::Cube, s.as_vec3(), Mat4::IDENTITY),
            Urdf::Sphere(r) => (MeshKind::Sphere, Vec3::splat(r as f32), Mat4::IDENTITY),
            Urdf::Cylinder { radius, length } | Urdf::Capsule { radius, length } => (
                MeshKind::Cylinder,
                v(radius as f32, length as f32, radius as f32),
                // URDF cylinders run along Z; the unit cylinder along Y.
                Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
            ),
        };
        let color = visual
            .color
            .map_or(SHELL, |c| [c[0] as f32, c[1] as f32, c[2] as f32, 1.0]);
        out.push(Instance {
            mesh,
            model: world * local * align * Mat4::from_scale(scale),
            color: tint(color),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn document(primitive: &str) -> String {
        format!(
            r##"<COLLADA><library_geometries><geometry><mesh>
<source id="pos"><float_array count="12">0 0 0 1 0 0 1 1 0 0 1 0</float_array>
<technique_common><accessor stride="3"/></technique_common></source>
<vertices id="verts"><input semantic="POSITION" source="#pos"/></vertices>
{primitive}
</mesh></geometry></library_geometries></COLLADA>"##
        )
    }

    #[test]
    fn collada_triangles_polylists_and_polygons_give_the_same_quad() {
        let triangles = document(
            r##"<triangles count="2"><input semantic="VERTEX" source="#verts" offset="0"/>
<input semantic="NORMAL" source="#n" offset="1"/><p>0 9 1 9 2 9 0 9 2 9 3 9</p></triangles>"##,
        );
        let polylist = document(
            r##"<polylist count="1"><input semantic="VERTEX" source="#verts" offset="0"/>
<vcount>4</vcount><p>0 1 2 3</p></polylist>"##,
        );
        let polygons = document(
            r##"<polygons count="1"><input semantic="VERTEX" source="#verts" offset="0"/>
<p>0 1 2 3</p></polygons>"##,
        );
        let expected = vec![
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
        ];
        for text in [triangles, polylist, polygons] {
            assert_eq!(collada_triangles(&text).unwrap(), expected, "{text}");
        }
    }

    #[test]
    fn a_collada_primitive_without_positions_is_refused_with_its_line() {
        let text = document(
            r##"<triangles count="1"><input semantic="VERTEX" source="#elsewhere" offset="0"/>
<p>0 1 2</p></triangles>"##,
        );
        let error = collada_triangles(&text).unwrap_err();
        assert!(
            error.contains("line 5") && error.contains("#elsewhere"),
            "{error}"
        );
    }

    #[test]
    fn fingers_reach_forward_when_open_and_curl_down_when_closed() {
        let tip = |open: f32| match hand_shapes(open, 1.0)[2].0 {
            Shape::Capsule(_, tip, _) => tip,
            other => panic!("a finger is a capsule, found {other:?}"),
        };
        let (open, closed) = (tip(1.0), tip(0.0));
        assert!(open.x > closed.x + 0.02, "open {open} closed {closed}");
        assert!(closed.z < open.z - 0.02, "open {open} closed {closed}");
    }

    #[test]
    fn the_right_side_mirrors_the_left() {
        let (left, right) = (
            link_shapes("LBicep", (1.0, 1.0)).unwrap(),
            link_shapes("RBicep", (1.0, 1.0)).unwrap(),
        );
        match (left[0].0, right[0].0) {
            (Shape::Capsule(a, b, _), Shape::Capsule(c, d, _)) => {
                assert_eq!((a.y, b.y), (-c.y, -d.y));
                assert!(a.y > 0.0 && b.y > 0.0, "the left arm lies at +Y");
            }
            other => panic!("the upper arm is a capsule: {other:?}"),
        }
        assert!(link_shapes("wheel_link", (1.0, 1.0)).is_none());
    }
}
