//! rerun recordings of a pipeline run: affect, the act and its reason, the schedule, the
//! skeleton per frame, NAO's joint angles and link transforms, and the safety layer's
//! adjustments, all on one `time` timeline (seconds from the start of the utterance).
//!
//! Entity paths (the test reads them back):
//! - `affect/valence`, `affect/arousal`, `affect/valence_smoothed`, `affect/arousal_smoothed`
//! - `policy/act` (text: the act, its rule and reason), `policy/act_index`
//! - `plan/segments` (text), `plan/schedule` (the scheduled act's index per frame)
//! - `skeleton/joints` (points), `skeleton/bones` (line strips)
//! - `nao/joints/<JointName>` (radians), `nao/links/<link name>` (transforms, NAO frame)
//! - `nao/limits` (one text entry per adjustment)
//!
//! - `executive/events` (one text entry per event during a delivery: the line, the decision,
//!   its rule and reason) and `executive/first_call_ms` (the event to its first call), at the
//!   event's time from the synchronised start
//!
//! A studio session ([`log_studio_session`]) holds an A/B pair and a valence/arousal trace.

use std::path::Path;

use anyhow::{Context, Result};
use engine::acts::TeachingAct;
use engine::motion::forward_kinematics;
use engine::pipeline::Outcome;
use engine::policy::{AffectSample, Decision};
use engine::robot::{Nao, UPPER_BODY};

/// The timeline everything is logged on.
pub const TIMELINE: &str = "time";

/// Logs one run. With `path`, the recording is written there (atomically: to a temporary
/// file beside it, renamed once complete); with `connect`, it streams to a viewer at the
/// default address.
pub fn log_outcome(outcome: &Outcome, nao: &Nao, path: Option<&Path>, connect: bool) -> Result<()> {
    match (path, connect) {
        (Some(p), _) => save(p, |rec| log_to(rec, outcome, nao)),
        (None, true) => {
            let rec = rerun::RecordingStreamBuilder::new("rgvlmd")
                .connect_grpc()
                .context("cannot connect to a rerun viewer (start one with `rerun`)")?;
            log_to(&rec, outcome, nao).context("cannot log to the rerun viewer")?;
            rec.flush_blocking()
                .context("cannot finish sending to the rerun viewer")?;
            Ok(())
        }
        (None, false) => anyhow::bail!("no rerun destination given"),
    }
}

/// Writes a delivery to `path`: its last turn's run (as [`log_outcome`] logs it, when there is
/// one) and the executive's log of the events during it (`play --listen`'s entries).
pub fn log_delivery(
    outcome: Option<&Outcome>,
    nao: &Nao,
    executive: &[serde_json::Value],
    path: &Path,
) -> Result<()> {
    save(path, |rec| {
        if let Some(outcome) = outcome {
            log_to(rec, outcome, nao)?;
        }
        for entry in executive {
            rec.set_duration_secs(TIMELINE, entry["at"].as_f64().unwrap_or(0.0).max(0.0));
            let decided = match entry["error"].as_str() {
                Some(error) => format!("not an event: {error}"),
                None => format!(
                    "{} ({})",
                    entry["action"].as_str().unwrap_or("?"),
                    entry["reason"].as_str().unwrap_or("")
                ),
            };
            let line = entry["line"].as_str().unwrap_or("").trim();
            rec.log(
                "executive/events",
                &rerun::TextLog::new(format!("{line} -> {decided}")),
            )?;
            if let Some(ms) = entry["first_call_ms"].as_f64() {
                rec.log("executive/first_call_ms", &rerun::Scalars::single(ms))?;
            }
        }
        Ok(())
    })
}

/// Writes a recording made by `log` to `path` atomically (a temporary file beside it, renamed
/// once complete).
fn save(
    path: &Path,
    log: impl FnOnce(&rerun::RecordingStream) -> rerun::RecordingStreamResult<()>,
) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording.rrd".into());
    let partial = path.with_file_name(format!(".{name}.{}.partial", std::process::id()));
    let written = (|| -> Result<()> {
        let rec = rerun::RecordingStreamBuilder::new("rgvlmd").save(&partial)?;
        log(&rec)?;
        rec.flush_blocking()?;
        drop(rec);
        std::fs::rename(&partial, path)?;
        Ok(())
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    written.with_context(|| format!("cannot write the rerun recording {}", path.display()))
}

/// One side of an A/B comparison, as the recording holds it.
pub struct RecordedSide<'a> {
    /// "A" or "B".
    pub name: &'a str,
    /// What it was generated with, what the recogniser saw and what the safety layer did.
    pub summary: String,
    /// Its NAO trajectory.
    pub trajectory: &'a engine::robot::NaoTrajectory,
}

/// Writes a studio session to `path`: each side of an A/B pair under `ab/A` and `ab/B`
/// (`summary` text, `nao/<Joint>` angles on the `time` timeline), and a valence/arousal trace
/// under `trace/` (`valence`, `arousal`, `valence_smoothed`, `arousal_smoothed`,
/// `act_index`, and `act` text with the rule) on the `sentence` timeline.
pub fn log_studio_session(
    path: &Path,
    sides: &[RecordedSide<'_>],
    trace: Option<(&[AffectSample], &[Decision])>,
) -> Result<()> {
    save(path, |rec| {
        for side in sides {
            rec.set_duration_secs(TIMELINE, 0.0);
            rec.log(
                format!("ab/{}/summary", side.name),
                &rerun::TextLog::new(side.summary.clone()),
            )?;
            for (angles, t) in side.trajectory.angles().iter().zip(side.trajectory.times()) {
                rec.set_duration_secs(TIMELINE, *t);
                for (joint, angle) in UPPER_BODY.iter().zip(angles) {
                    rec.log(
                        format!("ab/{}/nao/{joint}", side.name),
                        &rerun::Scalars::new([*angle]),
                    )?;
                }
            }
        }
        if let Some((samples, decisions)) = trace {
            for (i, (s, d)) in samples.iter().zip(decisions).enumerate() {
                rec.set_time_sequence("sentence", i as i64);
                rec.log("trace/valence", &rerun::Scalars::new([s.valence]))?;
                rec.log("trace/arousal", &rerun::Scalars::new([s.arousal]))?;
                rec.log(
                    "trace/valence_smoothed",
                    &rerun::Scalars::new([d.state.valence]),
                )?;
                rec.log(
                    "trace/arousal_smoothed",
                    &rerun::Scalars::new([d.state.arousal]),
                )?;
                rec.log("trace/act_index", &rerun::Scalars::new([act_index(d.act)]))?;
                rec.log(
                    "trace/act",
                    &rerun::TextLog::new(format!("{}: {}; {}", d.act.name(), d.rule, d.reason)),
                )?;
            }
        }
        Ok(())
    })
}

/// An act as a plottable number (its index).
fn act_index(act: TeachingAct) -> f64 {
    act.index() as f64
}

/// Logs everything of one run into `rec`, in the order of the data flow.
fn log_to(
    rec: &rerun::RecordingStream,
    outcome: &Outcome,
    nao: &Nao,
) -> rerun::RecordingStreamResult<()> {
    log_decision(rec, outcome)?;
    log_skeleton(rec, outcome)?;
    log_nao(rec, outcome, nao)?;
    log_limits(rec, outcome)
}

/// At time 0: the affect (raw and smoothed), the act with its rule and reason, the plan.
fn log_decision(
    rec: &rerun::RecordingStream,
    outcome: &Outcome,
) -> rerun::RecordingStreamResult<()> {
    let d = &outcome.decision;
    rec.set_duration_secs(TIMELINE, 0.0);
    rec.log(
        "affect/valence",
        &rerun::Scalars::new([outcome.affect.valence]),
    )?;
    rec.log(
        "affect/arousal",
        &rerun::Scalars::new([outcome.affect.arousal]),
    )?;
    rec.log(
        "affect/valence_smoothed",
        &rerun::Scalars::new([d.state.valence]),
    )?;
    rec.log(
        "affect/arousal_smoothed",
        &rerun::Scalars::new([d.state.arousal]),
    )?;
    rec.log(
        "policy/act",
        &rerun::TextLog::new(format!("{}: {}; {}", d.act.name(), d.rule, d.reason))
            .with_level(rerun::TextLogLevel::INFO),
    )?;
    rec.log("policy/act_index", &rerun::Scalars::new([act_index(d.act)]))?;
    rec.log(
        "plan/segments",
        &rerun::TextLog::new(outcome.plan.tagged_text()),
    )
}

/// Per frame of the clip: the scheduled act, the skeleton's joints and bones.
fn log_skeleton(
    rec: &rerun::RecordingStream,
    outcome: &Outcome,
) -> rerun::RecordingStreamResult<()> {
    let clip = &outcome.clip;
    let fps = clip.fps();
    let skeleton = clip.skeleton();
    let parents: Vec<Option<usize>> = skeleton.joints().iter().map(|j| j.parent).collect();
    let acts = outcome
        .conditions
        .act_frames
        .chunks(engine::reasoning::ACTS);
    for (f, schedule) in (0..clip.frame_count()).zip(acts) {
        rec.set_duration_secs(TIMELINE, f as f64 / fps);
        let scheduled = engine::reasoning::main_act(schedule);
        rec.log("plan/schedule", &rerun::Scalars::new([scheduled as f64]))?;
        let Some(values) = clip.frame(f) else {
            continue;
        };
        let pose = forward_kinematics(skeleton, values);
        let points: Vec<[f32; 3]> = pose
            .positions
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        rec.log("skeleton/joints", &rerun::Points3D::new(points.clone()))?;
        let bones: Vec<Vec<[f32; 3]>> = parents
            .iter()
            .enumerate()
            .filter_map(|(j, p)| p.map(|p| vec![points[p], points[j]]))
            .collect();
        rec.log("skeleton/bones", &rerun::LineStrips3D::new(bones))?;
    }
    Ok(())
}

/// Per key of NAO's trajectory: each joint's angle and each link's transform.
fn log_nao(
    rec: &rerun::RecordingStream,
    outcome: &Outcome,
    nao: &Nao,
) -> rerun::RecordingStreamResult<()> {
    let fps = outcome.clip.fps();
    let trajectory = &outcome.retargeted.trajectory;
    for (k, angles) in trajectory.angles().iter().enumerate() {
        let t = trajectory.times().get(k).copied().unwrap_or(k as f64 / fps);
        rec.set_duration_secs(TIMELINE, t);
        for (name, angle) in UPPER_BODY.iter().zip(angles) {
            rec.log(format!("nao/joints/{name}"), &rerun::Scalars::new([*angle]))?;
        }
        let world = nao
            .model
            .forward_kinematics(&nao.full_configuration(angles));
        for (link, transform) in nao.model.links.iter().zip(&world) {
            let q = transform.rotation;
            let p = transform.translation;
            rec.log(
                format!("nao/links/{}", link.name),
                &rerun::Transform3D::from_translation_rotation(
                    [p.x as f32, p.y as f32, p.z as f32],
                    rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
                ),
            )?;
        }
    }
    Ok(())
}

/// The safety layer's summary at time 0, then each adjustment at its time.
fn log_limits(rec: &rerun::RecordingStream, outcome: &Outcome) -> rerun::RecordingStreamResult<()> {
    let report = &outcome.retargeted.report;
    rec.set_duration_secs(TIMELINE, 0.0);
    rec.log(
        "nao/limits",
        &rerun::TextLog::new(if report.is_clean() {
            "safety layer: nothing changed".to_string()
        } else {
            format!("safety layer: {} adjustment(s)", report.events.len())
        }),
    )?;
    for event in &report.events {
        rec.set_duration_secs(TIMELINE, event.time);
        rec.log(
            "nao/limits",
            &rerun::TextLog::new(format!(
                "{}: {:?} bound, asked {:.4}, delivered {:.4}",
                UPPER_BODY[event.joint], event.kind, event.requested, event.delivered
            ))
            .with_level(rerun::TextLogLevel::WARN),
        )?;
    }
    Ok(())
}
