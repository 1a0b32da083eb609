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

use std::path::Path;

use anyhow::{Context, Result};
use engine::motion::forward_kinematics;
use engine::pipeline::Outcome;
use engine::policy::TeachingAct;
use engine::robot::{Nao, UPPER_BODY};

/// The timeline everything is logged on.
pub const TIMELINE: &str = "time";

/// Logs one run. With `path`, the recording is written there (atomically: to a temporary
/// file beside it, renamed once complete); with `connect`, it streams to a viewer at the
/// default address.
pub fn log_outcome(outcome: &Outcome, nao: &Nao, path: Option<&Path>, connect: bool) -> Result<()> {
    let builder = rerun::RecordingStreamBuilder::new("rgvlmd");
    match (path, connect) {
        (Some(p), _) => {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "recording.rrd".into());
            let partial = p.with_file_name(format!(".{name}.{}.partial", std::process::id()));
            let written = (|| -> Result<()> {
                let rec = builder.save(&partial)?;
                log_to(&rec, outcome, nao)?;
                rec.flush_blocking()?;
                drop(rec);
                std::fs::rename(&partial, p)?;
                Ok(())
            })();
            if written.is_err() {
                let _ = std::fs::remove_file(&partial);
            }
            written.with_context(|| format!("cannot write the rerun recording {}", p.display()))
        }
        (None, true) => {
            let rec = builder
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
