//! Choregraphe projects, the format NAO teachers open: a folder with `NAME.pml`, `manifest.xml`
//! and `behavior_1/behavior.xar`, whose behaviour is one timeline box holding every joint's
//! keys as Choregraphe writes them (`ActuatorCurve`s of `Key`s in degrees, hands as an open
//! fraction, explicit Bezier tangents), and, with speech, a box that plays `speech.wav` from the
//! behaviour's folder as the timeline starts. Also the reader of such timelines, so that an
//! export can be checked against the NAOqi one and a teacher's Choregraphe animation read.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::PathBuf;

use quick_xml::events::{BytesStart, Event};

use super::export::{AngleInterpolation, bezier_handles, ensure_safe_for};
use super::{ExportFormat, Nao, NaoTrajectory, RobotError, UPPER_BODY};

/// The behaviour's folder inside a project.
pub const BEHAVIOR_DIR: &str = "behavior_1";
/// The speech file inside the behaviour's folder.
pub const SPEECH_FILE: &str = "speech.wav";
/// Timeline rates tried, lowest first: the first at which every key lands on its own frame.
const FRAME_RATES: [u32; 5] = [25, 30, 50, 60, 100];

/// Where the joint's value is in degrees (`unit="0"`) or a fraction (`unit="1"`, the hands).
fn is_fraction(joint: &str) -> bool {
    joint.ends_with("Hand")
}

/// The timeline rate for these key times and each key's frame (1-based, strictly increasing).
fn frames_of(times: &[f64]) -> Result<(u32, Vec<u32>), RobotError> {
    for fps in FRAME_RATES {
        let frames: Vec<u32> = times
            .iter()
            .map(|t| ((t * fps as f64).round() as u32).max(1))
            .collect();
        if frames.windows(2).all(|w| w[0] < w[1]) {
            return Ok((fps, frames));
        }
    }
    Err(RobotError::Trajectory(format!(
        "keys closer than 1/{} s cannot be placed on a Choregraphe timeline",
        FRAME_RATES[FRAME_RATES.len() - 1]
    )))
}

/// The trajectory a Choregraphe timeline plays: the keys at their frames' times.
fn on_frames(
    trajectory: &NaoTrajectory,
    fps: u32,
    frames: &[u32],
) -> Result<NaoTrajectory, RobotError> {
    NaoTrajectory::new(
        frames.iter().map(|&f| f as f64 / fps as f64).collect(),
        trajectory.angles.clone(),
        trajectory.speed_fraction(),
    )
}

fn escape(text: &str) -> Cow<'_, str> {
    quick_xml::escape::escape(text)
}

const PORTS: &str = r#"<Input name="onLoad" type="1" type_size="1" nature="0" inner="1" tooltip="Signal sent when diagram is loaded." id="1" />
<Input name="onStart" type="1" type_size="1" nature="2" inner="0" tooltip="Box behavior starts when a signal is received on this input." id="2" />
<Input name="onStop" type="1" type_size="1" nature="3" inner="0" tooltip="Box behavior stops when a signal is received on this input." id="3" />
<Output name="onStopped" type="1" type_size="1" nature="1" inner="0" tooltip="Signal sent when box behavior is finished." id="4" />
"#;

/// The speech box's script: plays [`SPEECH_FILE`] from the behaviour's folder.
fn speech_script() -> String {
    format!(
        r#"class MyClass(GeneratedClass):
    def __init__(self):
        GeneratedClass.__init__(self)

    def onLoad(self):
        self.player = ALProxy("ALAudioPlayer")

    def onUnload(self):
        self.player.stopAll()

    def onInput_onStart(self):
        self.player.playFile(self.behaviorAbsolutePath() + "/{SPEECH_FILE}")
        self.onStopped()

    def onInput_onStop(self):
        self.onUnload()
        self.onStopped()
"#
    )
}

/// The timeline box's `ActuatorList`: one curve per joint, a key per trajectory key with
/// tangents of [`bezier_handles`] in frames (the curve `nao_bezier.json` gives).
fn actuator_list(trajectory: &NaoTrajectory, frames: &[u32]) -> String {
    let handles = bezier_handles(&frames.iter().map(|&f| f as f64).collect::<Vec<_>>());
    let mut xml = String::from("<ActuatorList model=\"nao\">\n");
    for (j, joint) in UPPER_BODY.iter().enumerate() {
        let fraction = is_fraction(joint);
        let _ = writeln!(
            xml,
            "<ActuatorCurve name=\"value\" actuator=\"{joint}\" recordable=\"1\" mute=\"0\" unit=\"{}\">",
            u8::from(fraction)
        );
        for (k, (&frame, &(before, after))) in frames.iter().zip(&handles).enumerate() {
            let angle = trajectory.angles[k][j];
            let value = if fraction { angle } else { angle.to_degrees() };
            let _ = writeln!(
                xml,
                "<Key frame=\"{frame}\" value=\"{value:.6}\"><Tangent side=\"left\" interpType=\"bezier\" abscissaParam=\"{:.6}\" ordinateParam=\"0\" /><Tangent side=\"right\" interpType=\"bezier\" abscissaParam=\"{after:.6}\" ordinateParam=\"0\" /></Key>",
                -before
            );
        }
        xml.push_str("</ActuatorCurve>\n");
    }
    xml.push_str("</ActuatorList>\n");
    xml
}

/// A box of the root diagram: its name, id, position, picture, script and inner content.
fn diagram_box(name: &str, id: u32, y: u32, bitmap: &str, script: &str, inner: &str) -> String {
    format!(
        "<Box name=\"{}\" id=\"{id}\" localization=\"8\" tooltip=\"{}\" x=\"200\" y=\"{y}\">\n<bitmap>{bitmap}</bitmap>\n<script language=\"4\">\n<content>\n<![CDATA[{script}]]>\n</content>\n</script>\n{PORTS}{inner}</Box>\n",
        escape(name),
        escape(name)
    )
}

/// The `behavior.xar` of a trajectory on the given frames, with a speech box when `speech`.
fn behavior_xar(
    title: &str,
    trajectory: &NaoTrajectory,
    fps: u32,
    frames: &[u32],
    speech: bool,
) -> String {
    let size = frames.last().copied().unwrap_or(1);
    let timeline = format!(
        "<Timeline enable=\"1\" fps=\"{fps}\" start_frame=\"1\" end_frame=\"-1\" size=\"{size}\">\n{}</Timeline>\n",
        actuator_list(trajectory, frames)
    );
    let mut diagram = diagram_box(
        "Gesture",
        1,
        40,
        "media/images/box/movement/move.png",
        "",
        &timeline,
    );
    // Root onStart -> each box's onStart; the gesture's onStopped -> root onStopped.
    let mut links = String::from(
        "<Link inputowner=\"1\" indexofinput=\"2\" outputowner=\"0\" indexofoutput=\"2\" />\n<Link inputowner=\"0\" indexofinput=\"4\" outputowner=\"1\" indexofoutput=\"4\" />\n",
    );
    if speech {
        diagram.push_str(&diagram_box(
            "Play speech",
            2,
            180,
            "media/images/box/interaction/play_music.png",
            &speech_script(),
            "",
        ));
        links.push_str(
            "<Link inputowner=\"2\" indexofinput=\"2\" outputowner=\"0\" indexofoutput=\"2\" />\n",
        );
    }
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<ChoregrapheProject xmlns=\"http://www.aldebaran-robotics.com/schema/choregraphe/project.xsd\" xar_version=\"3\">\n<Box name=\"root\" id=\"-1\" localization=\"8\" tooltip=\"{}\" x=\"0\" y=\"0\">\n<bitmap>media/images/box/root.png</bitmap>\n<script language=\"4\">\n<content>\n<![CDATA[]]>\n</content>\n</script>\n{PORTS}<Timeline enable=\"0\">\n<BehaviorLayer name=\"behavior_layer1\">\n<BehaviorKeyframe name=\"keyframe1\" index=\"1\">\n<Diagram>\n{diagram}{links}</Diagram>\n</BehaviorKeyframe>\n</BehaviorLayer>\n</Timeline>\n</Box>\n</ChoregrapheProject>\n",
        escape(title)
    )
}

/// A package id Choregraphe accepts: letters, digits, `-` and `_`.
fn package_id(name: &str) -> String {
    let id: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if id.is_empty() { "gesture".into() } else { id }
}

/// Every file of a Choregraphe project of `trajectory` (paths relative to the project folder,
/// with their bytes): `NAME.pml`, `manifest.xml`, `behavior_1/behavior.xar` and, with `speech`
/// (WAV bytes), `behavior_1/speech.wav`. The trajectory as the timeline plays it (keys on its
/// frames, Bezier curves) is checked against every limit first; an unsafe one is refused.
pub fn project_files(
    name: &str,
    nao: &Nao,
    trajectory: &NaoTrajectory,
    speech: Option<&[u8]>,
) -> Result<Vec<(PathBuf, Vec<u8>)>, RobotError> {
    let (fps, frames) = frames_of(&trajectory.times)?;
    ensure_safe_for(
        nao,
        &on_frames(trajectory, fps, &frames)?,
        ExportFormat::Bezier,
    )?;
    let id = package_id(name);
    let title = escape(name);
    let speech_resource = if speech.is_some() {
        format!(
            "<Resources>\n<File name=\"speech\" src=\"{BEHAVIOR_DIR}/{SPEECH_FILE}\" />\n</Resources>\n"
        )
    } else {
        "<Resources />\n".to_string()
    };
    let pml = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<Package name=\"{id}\" format_version=\"4\">\n<Manifest src=\"manifest.xml\" />\n<BehaviorDescriptions>\n<BehaviorDescription name=\"behavior\" src=\"{BEHAVIOR_DIR}\" xar=\"behavior.xar\" />\n</BehaviorDescriptions>\n<Dialogs />\n{speech_resource}<Topics />\n<IgnoredPaths />\n</Package>\n"
    );
    let manifest = format!(
        "<?xml version='1.0' encoding='UTF-8'?>\n<package uuid=\"{id}\" version=\"1.0.0\">\n<names>\n<name lang=\"en_US\">{title}</name>\n</names>\n<supportedLanguages>\n<language>en_US</language>\n</supportedLanguages>\n<descriptionLanguages>\n<language>en_US</language>\n</descriptionLanguages>\n<contents>\n<behaviorContent path=\"{BEHAVIOR_DIR}\">\n<nature>interactive</nature>\n<permissions />\n</behaviorContent>\n</contents>\n</package>\n"
    );
    let mut files = vec![
        (PathBuf::from(format!("{id}.pml")), pml.into_bytes()),
        (PathBuf::from("manifest.xml"), manifest.into_bytes()),
        (
            PathBuf::from(BEHAVIOR_DIR).join("behavior.xar"),
            behavior_xar(name, trajectory, fps, &frames, speech.is_some()).into_bytes(),
        ),
    ];
    if let Some(bytes) = speech {
        files.push((
            PathBuf::from(BEHAVIOR_DIR).join(SPEECH_FILE),
            bytes.to_vec(),
        ));
    }
    Ok(files)
}

/// One joint's curve of a Choregraphe timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorCurve {
    /// The joint (`actuator`).
    pub actuator: String,
    /// Values in degrees (`unit="0"`) or as a fraction (`unit="1"`).
    pub in_degrees: bool,
    /// The keys: frame and value, as written.
    pub keys: Vec<(u32, f64)>,
}

/// The motion of a Choregraphe timeline box.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Frames per second.
    pub fps: u32,
    /// The curves, in file order.
    pub curves: Vec<ActuatorCurve>,
}

impl Timeline {
    /// The `angleInterpolation` arguments of the upper-body joints (radians, seconds from the
    /// start: frame / fps); a joint missing from the timeline is an error naming it.
    pub fn angle_interpolation(&self, source: &str) -> Result<AngleInterpolation, RobotError> {
        let mut angle_lists = Vec::with_capacity(UPPER_BODY.len());
        let mut time_lists = Vec::with_capacity(UPPER_BODY.len());
        for joint in UPPER_BODY {
            let curve = self
                .curves
                .iter()
                .find(|c| c.actuator == joint)
                .ok_or_else(|| {
                    RobotError::Trajectory(format!(
                        "{source}: the timeline has no curve for {joint}"
                    ))
                })?;
            angle_lists.push(
                curve
                    .keys
                    .iter()
                    .map(|&(_, v)| if curve.in_degrees { v.to_radians() } else { v })
                    .collect(),
            );
            time_lists.push(
                curve
                    .keys
                    .iter()
                    .map(|&(f, _)| f as f64 / self.fps as f64)
                    .collect(),
            );
        }
        Ok(AngleInterpolation {
            names: UPPER_BODY.iter().map(|s| s.to_string()).collect(),
            angle_lists,
            time_lists,
            is_absolute: true,
        })
    }
}

/// The line (1-based) of a byte offset in `text`.
fn line_of(text: &str, offset: u64) -> usize {
    let end = (offset as usize).min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// An attribute's value, or an error naming the element, the attribute and the line.
fn attribute(
    element: &BytesStart<'_>,
    name: &str,
    bad: &dyn Fn(String) -> RobotError,
) -> Result<String, RobotError> {
    let tag = String::from_utf8_lossy(element.name().as_ref()).into_owned();
    match element.try_get_attribute(name) {
        Ok(Some(a)) => a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map(|v| v.into_owned())
            .map_err(|e| bad(format!("<{tag}> attribute {name}: {e}"))),
        Ok(None) => Err(bad(format!("<{tag}> has no {name} attribute"))),
        Err(e) => Err(bad(format!("<{tag}>: {e}"))),
    }
}

/// Reads the first motion timeline (a `Timeline` with an `ActuatorList`) of a `behavior.xar`.
/// Errors name `source` and the line: malformed XML, a key without a frame or value, a
/// non-numeric one, or no timeline with curves at all.
pub fn read_timeline(xml: &str, source: &str) -> Result<Timeline, RobotError> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut fps_stack: Vec<Option<u32>> = Vec::new();
    let mut timeline: Option<Timeline> = None;
    let mut current: Option<ActuatorCurve> = None;
    loop {
        let position = reader.buffer_position();
        let bad = |message: String| {
            RobotError::Trajectory(format!(
                "{source}: line {}: {message}",
                line_of(xml, position)
            ))
        };
        let event = reader.read_event().map_err(|e| {
            RobotError::Trajectory(format!(
                "{source}: line {}: not well-formed XML: {e}",
                line_of(xml, reader.error_position())
            ))
        })?;
        match event {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let empty = matches!(event, Event::Empty(_));
                match e.name().as_ref() {
                    b"Timeline" => {
                        let fps = match e.try_get_attribute("fps") {
                            Ok(Some(_)) => {
                                let text = attribute(e, "fps", &bad)?;
                                Some(text.parse::<u32>().ok().filter(|&f| f > 0).ok_or_else(
                                    || {
                                        bad(format!(
                                            "<Timeline> fps {text:?} is not a positive whole number"
                                        ))
                                    },
                                )?)
                            }
                            _ => None,
                        };
                        if !empty {
                            fps_stack.push(fps);
                        }
                    }
                    b"ActuatorCurve" => {
                        let Some(Some(_)) = fps_stack.last() else {
                            return Err(bad(
                                "<ActuatorCurve> outside a timeline with an fps".into()
                            ));
                        };
                        let unit = attribute(e, "unit", &bad).unwrap_or_else(|_| "0".into());
                        let curve = ActuatorCurve {
                            actuator: attribute(e, "actuator", &bad)?,
                            in_degrees: unit.trim() != "1",
                            keys: Vec::new(),
                        };
                        if empty {
                            finish_curve(&mut timeline, &fps_stack, curve);
                        } else {
                            current = Some(curve);
                        }
                    }
                    b"Key" if current.is_some() => {
                        let frame = attribute(e, "frame", &bad)?;
                        let value = attribute(e, "value", &bad)?;
                        let frame = frame.trim().parse::<u32>().map_err(|_| {
                            bad(format!("<Key> frame {frame:?} is not a whole number"))
                        })?;
                        let value = value
                            .trim()
                            .parse::<f64>()
                            .ok()
                            .filter(|v| v.is_finite())
                            .ok_or_else(|| bad(format!("<Key> value {value:?} is not a number")))?;
                        if let Some(c) = current.as_mut() {
                            c.keys.push((frame, value));
                        }
                    }
                    _ => {}
                }
            }
            Event::End(ref e) => match e.name().as_ref() {
                b"ActuatorCurve" => {
                    if let Some(curve) = current.take() {
                        finish_curve(&mut timeline, &fps_stack, curve);
                    }
                }
                b"Timeline" => {
                    fps_stack.pop();
                    if timeline.is_some() {
                        break;
                    }
                }
                _ => {}
            },
            Event::Eof => break,
            _ => {}
        }
    }
    timeline.ok_or_else(|| {
        RobotError::Trajectory(format!("{source}: no timeline with actuator curves"))
    })
}

/// Adds a finished curve to the timeline being read (the innermost timeline's rate).
fn finish_curve(
    timeline: &mut Option<Timeline>,
    fps_stack: &[Option<u32>],
    mut curve: ActuatorCurve,
) {
    let fps = fps_stack.iter().rev().find_map(|f| *f).unwrap_or(25);
    curve.keys.sort_by_key(|k| k.0);
    timeline
        .get_or_insert_with(|| Timeline {
            fps,
            curves: Vec::new(),
        })
        .curves
        .push(curve);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// NAO's StandInit arms, every joint swaying a little, keys 1/30 s apart.
    fn wave() -> NaoTrajectory {
        let rest = [
            0.0, 0.0, 1.4, 0.3, -1.39, -1.0, 0.0, 0.3, 1.4, -0.3, 1.39, 1.0, 0.0, 0.3,
        ];
        // A lead-in long enough to come from any posture.
        let times: Vec<f64> = (1..=40).map(|k| 1.5 + k as f64 / 30.0).collect();
        let angles = times
            .iter()
            .map(|t| {
                let mut a = rest;
                for (j, v) in a.iter_mut().enumerate() {
                    *v += 0.05 * (t * 3.0 + j as f64).sin();
                }
                a
            })
            .collect();
        NaoTrajectory::new(times, angles, 0.6).unwrap()
    }

    #[test]
    fn a_project_round_trips_to_the_naoqi_export_within_a_tenth_of_a_degree() {
        let nao = Nao::embedded().unwrap();
        let trajectory = wave();
        let files = project_files("Well done!", &nao, &trajectory, Some(b"RIFF")).unwrap();
        let names: Vec<String> = files.iter().map(|(p, _)| p.display().to_string()).collect();
        assert_eq!(
            names,
            [
                "Well_done_.pml",
                "manifest.xml",
                "behavior_1/behavior.xar",
                "behavior_1/speech.wav"
            ]
        );
        let xar = String::from_utf8(files[2].1.clone()).unwrap();
        let timeline = read_timeline(&xar, "behavior.xar").unwrap();
        assert_eq!(timeline.fps, 30, "keys 1/30 s apart fit 30 fps, not 25");
        assert_eq!(timeline.curves.len(), 14);
        let back = timeline.angle_interpolation("behavior.xar").unwrap();
        let naoqi = super::super::export::angle_interpolation(&trajectory);
        assert_eq!(back.names, naoqi.names);
        for j in 0..14 {
            assert_eq!(back.angle_lists[j].len(), naoqi.angle_lists[j].len());
            for (a, b) in back.angle_lists[j].iter().zip(&naoqi.angle_lists[j]) {
                assert!(
                    (a - b).to_degrees().abs() < 0.1,
                    "{}: {a} vs {b}",
                    naoqi.names[j]
                );
            }
            for (a, b) in back.time_lists[j].iter().zip(&naoqi.time_lists[j]) {
                assert!((a - b).abs() <= 0.5 / 30.0 + 1e-9, "time {a} vs {b}");
            }
        }
        let hands = timeline
            .curves
            .iter()
            .find(|c| c.actuator == "LHand")
            .unwrap();
        assert!(!hands.in_degrees, "hands are an open fraction");
        assert!(xar.contains("ALAudioPlayer") && xar.contains("speech.wav"));
    }

    #[test]
    fn keys_too_close_for_any_rate_and_unsafe_motion_are_refused() {
        let nao = Nao::embedded().unwrap();
        let close = NaoTrajectory::new(vec![1.0, 1.001], vec![[0.0; 14]; 2], 0.6).unwrap();
        let e = project_files("x", &nao, &close, None).unwrap_err();
        assert!(e.to_string().contains("1/100 s"), "{e}");
        let fast = NaoTrajectory::new(vec![1.0, 1.04], vec![[0.0; 14], [1.5; 14]], 0.6).unwrap();
        assert!(matches!(
            project_files("x", &nao, &fast, None),
            Err(RobotError::Unsafe(_))
        ));
    }

    #[test]
    fn bad_timelines_name_the_line_and_what_is_wrong() {
        let head = "<ChoregrapheProject>\n<Timeline fps=\"25\">\n<ActuatorList>\n";
        for (body, expected) in [
            (
                "<ActuatorCurve actuator=\"HeadYaw\" unit=\"0\">\n<Key frame=\"x\" value=\"1\" />\n</ActuatorCurve>",
                "line 5: <Key> frame \"x\"",
            ),
            (
                "<ActuatorCurve actuator=\"HeadYaw\" unit=\"0\">\n<Key frame=\"3\" />\n</ActuatorCurve>",
                "line 5: <Key> has no value",
            ),
            (
                "<ActuatorCurve unit=\"0\">\n</ActuatorCurve>",
                "line 4: <ActuatorCurve> has no actuator",
            ),
            (
                "<ActuatorCurve actuator=\"HeadYaw\">\n<Key frame=\"3\" value=\"1\">\n</ActuatorCurve>",
                "not well-formed",
            ),
        ] {
            let xml =
                format!("{head}{body}\n</ActuatorList>\n</Timeline>\n</ChoregrapheProject>\n");
            let e = read_timeline(&xml, "b.xar").unwrap_err().to_string();
            assert!(
                e.starts_with("invalid trajectory: b.xar: ") && e.contains(expected),
                "{expected}: {e}"
            );
        }
        let e = read_timeline("<ChoregrapheProject />", "b.xar").unwrap_err();
        assert!(e.to_string().contains("no timeline"), "{e}");
        let one = format!(
            "{head}<ActuatorCurve actuator=\"HeadYaw\" unit=\"0\"><Key frame=\"1\" value=\"1\" /></ActuatorCurve></ActuatorList></Timeline></ChoregrapheProject>"
        );
        let e = read_timeline(&one, "b.xar")
            .unwrap()
            .angle_interpolation("b.xar")
            .unwrap_err();
        assert!(e.to_string().contains("no curve for HeadPitch"), "{e}");
    }
}
