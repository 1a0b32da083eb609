//! BVH (Biovision Hierarchy) reading and writing.
//!
//! The reader accepts any channel order, six-channel joints anywhere in the hierarchy, several
//! roots, and braces on the same line as their keyword. It rejects malformed input with the line
//! and what was expected, never panics, and never sizes an allocation by an unchecked number
//! from the file. The writer produces the layout Blender's importer and the Python `bvh` package
//! read, with every number written in Rust's shortest round-trip form.

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec3;

use super::MotionError;
use super::skeleton::{Channel, Clip, Joint, Skeleton};

/// Deepest joint nesting accepted; real skeletons stay far below it.
pub const MAX_DEPTH: usize = 256;

/// Reads a BVH file.
pub fn read_bvh_file(path: &Path) -> Result<Clip, MotionError> {
    let bytes = std::fs::read(path).map_err(|source| MotionError::Io {
        file: path.display().to_string(),
        source,
    })?;
    parse_bvh(&bytes, &path.display().to_string())
}

/// Parses BVH text; `source` names the input in error messages.
pub fn parse_bvh(bytes: &[u8], source: &str) -> Result<Clip, MotionError> {
    let text = match std::str::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            return Err(parse_error(source, line, "the file is not UTF-8 text"));
        }
    };
    Parser {
        source,
        text,
        pos: 0,
        line: 1,
    }
    .parse()
}

fn parse_error(source: &str, line: usize, message: impl Into<String>) -> MotionError {
    MotionError::Parse {
        file: source.to_string(),
        line,
        message: message.into(),
    }
}

struct Parser<'a> {
    source: &'a str,
    text: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Parser<'a> {
    fn error(&self, line: usize, message: impl Into<String>) -> MotionError {
        parse_error(self.source, line, message)
    }

    /// The next white-space separated token with its line, or `None` at the end of the text.
    fn token(&mut self) -> Option<(usize, &'a str)> {
        let bytes = self.text.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos].is_ascii_whitespace() {
            if bytes[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos == bytes.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < bytes.len() && !bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some((self.line, &self.text[start..self.pos]))
    }

    fn expect_token(&mut self, what: &str) -> Result<(usize, &'a str), MotionError> {
        let line = self.line;
        self.token()
            .ok_or_else(|| self.error(line, format!("the file ends where {what} was expected")))
    }

    fn expect_keyword(&mut self, keyword: &str) -> Result<usize, MotionError> {
        let (line, token) = self.expect_token(&format!("`{keyword}`"))?;
        if token.eq_ignore_ascii_case(keyword) {
            Ok(line)
        } else {
            Err(self.error(line, format!("expected `{keyword}`, found `{token}`")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, MotionError> {
        let (line, token) = self.expect_token(what)?;
        parse_finite(token).ok_or_else(|| {
            self.error(
                line,
                format!("expected {what} (a finite number), found `{token}`"),
            )
        })
    }

    fn offset(&mut self) -> Result<DVec3, MotionError> {
        self.expect_keyword("OFFSET")?;
        Ok(DVec3::new(
            self.number("the OFFSET x value")?,
            self.number("the OFFSET y value")?,
            self.number("the OFFSET z value")?,
        ))
    }

    fn parse(mut self) -> Result<Clip, MotionError> {
        self.expect_keyword("HIERARCHY")?;
        let mut joints: Vec<Joint> = Vec::new();
        loop {
            let (line, token) = self.expect_token("`ROOT` or `MOTION`")?;
            if token.eq_ignore_ascii_case("MOTION") {
                break;
            }
            if !token.eq_ignore_ascii_case("ROOT") {
                return Err(self.error(
                    line,
                    format!("expected `ROOT` or `MOTION`, found `{token}`"),
                ));
            }
            self.joint(&mut joints, None, 0)?;
        }
        if joints.is_empty() {
            return Err(self.error(self.line, "the hierarchy has no ROOT joint"));
        }
        let skeleton = Skeleton::new(joints).map_err(|e| self.error(self.line, e.to_string()))?;
        self.motion(skeleton)
    }

    /// Parses a joint after its ROOT or JOINT keyword, with all its descendants.
    fn joint(
        &mut self,
        joints: &mut Vec<Joint>,
        parent: Option<usize>,
        depth: usize,
    ) -> Result<(), MotionError> {
        let (name_line, name) = self.expect_token("a joint name")?;
        if depth >= MAX_DEPTH {
            return Err(self.error(
                name_line,
                format!("joint `{name}` is nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        if name == "{" {
            return Err(self.error(name_line, "expected a joint name before `{`"));
        }
        if let Some(existing) = joints.iter().find(|j| j.name == name) {
            return Err(self.error(
                name_line,
                format!(
                    "joint name `{}` is used twice; joint names must be unique",
                    existing.name
                ),
            ));
        }
        self.expect_keyword("{")?;
        let offset = self.offset()?;
        let index = joints.len();
        joints.push(Joint {
            name: name.to_string(),
            parent,
            offset,
            channels: Vec::new(),
            end_site: None,
        });
        loop {
            let (line, token) = self.expect_token("`CHANNELS`, `JOINT`, `End Site` or `}`")?;
            match token {
                "}" => return Ok(()),
                t if t.eq_ignore_ascii_case("CHANNELS") => {
                    if !joints[index].channels.is_empty() {
                        return Err(
                            self.error(line, format!("joint `{name}` has a second CHANNELS line"))
                        );
                    }
                    joints[index].channels = self.channels(name)?;
                }
                t if t.eq_ignore_ascii_case("JOINT") => {
                    self.joint(joints, Some(index), depth + 1)?
                }
                t if t.eq_ignore_ascii_case("End") => {
                    self.expect_keyword("Site")?;
                    if joints[index].end_site.is_some() {
                        return Err(
                            self.error(line, format!("joint `{name}` has a second End Site"))
                        );
                    }
                    self.expect_keyword("{")?;
                    let site = self.offset()?;
                    self.expect_keyword("}")?;
                    joints[index].end_site = Some(site);
                }
                other => {
                    return Err(self.error(
                        line,
                        format!("expected `CHANNELS`, `JOINT`, `End Site` or `}}` in joint `{name}`, found `{other}`"),
                    ));
                }
            }
        }
    }

    fn channels(&mut self, joint: &str) -> Result<Vec<Channel>, MotionError> {
        let (line, token) = self.expect_token("the channel count")?;
        let count: usize = token.parse().ok().filter(|&n| n <= 6).ok_or_else(|| {
            self.error(
                line,
                format!("expected a channel count from 0 to 6, found `{token}`"),
            )
        })?;
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let (line, token) = self.expect_token("a channel name")?;
            let channel = Channel::parse(token).ok_or_else(|| {
                self.error(
                    line,
                    format!(
                        "unknown channel `{token}` in joint `{joint}`; expected one of Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation (the count says {count})"
                    ),
                )
            })?;
            if channels.contains(&channel) {
                return Err(self.error(
                    line,
                    format!("channel `{token}` is listed twice in joint `{joint}`"),
                ));
            }
            channels.push(channel);
        }
        Ok(channels)
    }

    fn motion(mut self, skeleton: Skeleton) -> Result<Clip, MotionError> {
        let line = self.expect_keyword("Frames:")?;
        let (count_line, token) = self.expect_token("the frame count")?;
        let declared: usize = token.parse().map_err(|_| {
            self.error(
                count_line,
                format!("expected a whole number of frames, found `{token}`"),
            )
        })?;
        let _ = line;
        self.expect_keyword("Frame")?;
        self.expect_keyword("Time:")?;
        let (time_line, token) = self.expect_token("the frame time")?;
        let frame_time = parse_finite(token).filter(|t| *t > 0.0).ok_or_else(|| {
            self.error(
                time_line,
                format!("expected a positive frame time in seconds, found `{token}`"),
            )
        })?;
        // Frame data starts on the line after the frame time.
        let rest = &self.text[self.pos..];
        let (tail, data) = rest.split_once('\n').unwrap_or((rest, ""));
        if !tail.trim().is_empty() {
            return Err(self.error(
                time_line,
                format!("unexpected `{}` after the frame time", tail.trim()),
            ));
        }
        let stride = skeleton.channel_count();
        if stride == 0 && declared > 0 {
            return Err(self.error(count_line, "frames are declared but no joint has channels"));
        }
        // Every value needs at least two bytes (a digit and a separator): this bounds the
        // reservation by the file's real size, whatever the header claims.
        let capacity = declared.saturating_mul(stride).min(data.len() / 2 + 1);
        let mut values = Vec::with_capacity(capacity);
        let mut frames = 0usize;
        let mut line_no = time_line;
        for raw in data.split('\n') {
            line_no += 1;
            let before = values.len();
            for token in raw.split_ascii_whitespace() {
                if frames == declared {
                    return Err(self.error(
                        line_no,
                        format!("found data after the {declared} frames the header declares"),
                    ));
                }
                let value = parse_finite(token).ok_or_else(|| {
                    self.error(
                        line_no,
                        format!(
                            "expected a finite number for value {} of frame {}, found `{token}`",
                            values.len() - before + 1,
                            frames + 1
                        ),
                    )
                })?;
                if values.len() - before == stride {
                    return Err(self.error(
                        line_no,
                        format!("frame {} has more than the {stride} values the hierarchy's channels need", frames + 1),
                    ));
                }
                values.push(value);
            }
            let found = values.len() - before;
            if found == 0 {
                continue;
            }
            if found != stride {
                return Err(self.error(
                    line_no,
                    format!(
                        "frame {} has {found} values; the hierarchy's channels need {stride}",
                        frames + 1
                    ),
                ));
            }
            frames += 1;
        }
        if frames < declared {
            return Err(self.error(
                line_no,
                format!(
                    "the file ends after {frames} of the {declared} frames the header declares"
                ),
            ));
        }
        Clip::new(skeleton, frame_time, values).map_err(|e| self.error(line_no, e.to_string()))
    }
}

/// A finite f64 from a token; `None` for anything else (including `nan` and `inf`).
fn parse_finite(token: &str) -> Option<f64> {
    token.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// BVH text of a clip. Joints are written depth-first (as BVH requires), with each frame's
/// values permuted to match, so any valid skeleton order round-trips by joint name.
pub fn write_bvh(clip: &Clip) -> String {
    let skeleton = clip.skeleton();
    let mut out = String::with_capacity(64 * skeleton.len() + 10 * clip.values().len());
    out.push_str("HIERARCHY\n");
    let mut order = Vec::with_capacity(skeleton.len());
    for (root, joint) in skeleton.joints().iter().enumerate() {
        if joint.parent.is_none() {
            write_joint(&mut out, skeleton, root, 0, &mut order);
        }
    }
    let _ = writeln!(
        out,
        "MOTION\nFrames: {}\nFrame Time: {}",
        clip.frame_count(),
        clip.frame_time()
    );
    for frame in clip.frames() {
        let mut first = true;
        for &j in &order {
            let start = skeleton.channel_start(j);
            for v in &frame[start..start + skeleton.joints()[j].channels.len()] {
                if !first {
                    out.push(' ');
                }
                first = false;
                let _ = write!(out, "{v}");
            }
        }
        out.push('\n');
    }
    out
}

/// Writes one joint and its subtree, recording the depth-first order of the joints written.
fn write_joint(
    out: &mut String,
    skeleton: &Skeleton,
    index: usize,
    depth: usize,
    order: &mut Vec<usize>,
) {
    order.push(index);
    let joint = &skeleton.joints()[index];
    let pad = "\t".repeat(depth);
    let keyword = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let o = joint.offset;
    let _ = writeln!(
        out,
        "{pad}{keyword} {}\n{pad}{{\n{pad}\tOFFSET {} {} {}",
        joint.name, o.x, o.y, o.z
    );
    if !joint.channels.is_empty() {
        let _ = write!(out, "{pad}\tCHANNELS {}", joint.channels.len());
        for c in &joint.channels {
            let _ = write!(out, " {}", c.name());
        }
        out.push('\n');
    }
    for child in skeleton.children(index) {
        write_joint(out, skeleton, child, depth + 1, order);
    }
    if let Some(e) = joint.end_site {
        let _ = writeln!(
            out,
            "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {} {} {}\n{pad}\t}}",
            e.x, e.y, e.z
        );
    }
    let _ = writeln!(out, "{pad}}}");
}

/// Writes a clip as a BVH file, atomically: a crash never leaves a half-written file.
pub fn write_bvh_file(clip: &Clip, path: &Path) -> Result<(), MotionError> {
    crate::io::write_atomic(path, write_bvh(clip).as_bytes()).map_err(|source| MotionError::Io {
        file: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n1 2 3 4 5 6 7 8 9\n1.5 2.5 3.5 4.5 5.5 6.5 7.5 8.5 9.5\n";

    fn err(text: &str) -> String {
        parse_bvh(text.as_bytes(), "t.bvh").unwrap_err().to_string()
    }

    #[test]
    fn reads_a_small_file() {
        let clip = parse_bvh(SMALL.as_bytes(), "t.bvh").unwrap();
        assert_eq!(clip.skeleton().len(), 2);
        assert_eq!(clip.frame_count(), 2);
        assert_eq!(clip.frame(1).unwrap()[8], 9.5);
        assert_eq!(
            clip.skeleton().joints()[1].end_site,
            Some(DVec3::new(0.0, 5.0, 0.0))
        );
        assert_eq!(clip.skeleton().joints()[1].parent, Some(0));
    }

    #[test]
    fn write_then_read_is_identical() {
        let clip = parse_bvh(SMALL.as_bytes(), "t.bvh").unwrap();
        let again = parse_bvh(write_bvh(&clip).as_bytes(), "w.bvh").unwrap();
        assert_eq!(clip, again);
    }

    #[test]
    fn bad_input_names_the_line_and_what_was_expected() {
        let cases: Vec<(String, &str)> = vec![
            (
                SMALL.replace("HIERARCHY", "HIERARCHX"),
                "line 1: expected `HIERARCHY`",
            ),
            (SMALL[..120].to_string(), "the file ends"),
            (
                SMALL.replace("CHANNELS 3", "CHANNELS 4"),
                "line 10: unknown channel `End`",
            ),
            (
                SMALL.replace("CHANNELS 3", "CHANNELS 9"),
                "line 9: expected a channel count from 0 to 6",
            ),
            (
                SMALL.replace(
                    "Xrotation Yrotation\n\t\tEnd",
                    "Xrotation Wrotation\n\t\tEnd",
                ),
                "line 9: unknown channel `Wrotation`",
            ),
            (
                SMALL.replace("4.5 5.5", "4.5 abc"),
                "line 20: expected a finite number for value 5 of frame 2",
            ),
            (
                SMALL.replace("4.5 5.5", "4.5 NaN"),
                "line 20: expected a finite number",
            ),
            (
                SMALL.replace("4.5 5.5", "4.5 inf"),
                "line 20: expected a finite number",
            ),
            (
                SMALL.replace("Frames: 2", "Frames: 3"),
                "ends after 2 of the 3 frames",
            ),
            (
                SMALL.replace("Frames: 2", "Frames: 18446744073709551615"),
                "ends after 2 of the 18446744073709551615",
            ),
            (
                SMALL.replace("Frames: 2", "Frames: 1"),
                "line 20: found data after the 1 frames",
            ),
            (
                SMALL.replace("Frames: 2", "Frames: -1"),
                "line 17: expected a whole number of frames",
            ),
            (
                SMALL.replace("0.0333333", "0"),
                "line 18: expected a positive frame time",
            ),
            (
                SMALL.replace("0.0333333", "-0.1"),
                "line 18: expected a positive frame time",
            ),
            (
                SMALL.replace("JOINT Spine", "JOINT Hips"),
                "line 6: joint name `Hips` is used twice",
            ),
            (
                SMALL.replace("7 8 9\n", "7 8\n"),
                "line 19: frame 1 has 8 values; the hierarchy's channels need 9",
            ),
            (
                SMALL.replace("7 8 9\n", "7 8 9 10\n"),
                "line 19: frame 1 has more than the 9 values",
            ),
            (
                SMALL.replace(
                    "Zrotation Xrotation Yrotation\n\t\tEnd",
                    "Zrotation Xrotation Zrotation\n\t\tEnd",
                ),
                "listed twice",
            ),
            (
                SMALL.replace("OFFSET 0 10 0", "OFFSET 0 1e999 0"),
                "line 8: expected the OFFSET y value",
            ),
        ];
        for (text, expected) in cases {
            let message = err(&text);
            assert!(
                message.contains(expected),
                "expected {expected:?} in {message:?}"
            );
            assert!(message.starts_with("t.bvh"), "{message}");
        }
    }

    #[test]
    fn absurd_nesting_is_refused_without_recursion_overflow() {
        let mut text = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n");
        for i in 1..100_000 {
            text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 0 0\n"));
        }
        assert!(err(&text).contains("nested deeper than 256 levels"));
    }

    #[test]
    fn braces_on_keyword_lines_and_several_roots_are_read() {
        let text = "HIERARCHY\nROOT a { OFFSET 0 0 0 CHANNELS 1 Yrotation }\nROOT b { OFFSET 1 0 0 CHANNELS 1 Xposition }\nMOTION\nFrames: 1\nFrame Time: 0.5\n10 20\n";
        let clip = parse_bvh(text.as_bytes(), "t.bvh").unwrap();
        assert_eq!(clip.skeleton().len(), 2);
        assert_eq!(clip.skeleton().joints()[1].parent, None);
        let again = parse_bvh(write_bvh(&clip).as_bytes(), "w").unwrap();
        assert_eq!(clip, again);
    }

    #[test]
    fn non_utf8_is_refused_with_its_line() {
        let mut bytes = SMALL.as_bytes().to_vec();
        bytes[30] = 0xff;
        let message = parse_bvh(&bytes, "t.bvh").unwrap_err().to_string();
        assert!(
            message.contains("line 4") && message.contains("UTF-8"),
            "{message}"
        );
    }
}
