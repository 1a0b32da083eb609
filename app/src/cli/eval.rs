//! `rgvlmd eval stats` (motion statistics of any BVH set) and `rgvlmd eval ablation` (the
//! conditioning ablation: trains or loads the five variants, measures each on the same
//! held-out speech, and writes a Markdown report with tables and heatmaps).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::acts::TeachingAct;
use engine::corpus::read_packed;
use engine::diffusion::{RapidMotion, RunControl, TrainConfig, default_device, train};
use engine::experiments::ablation::{
    AblationOptions, AblationReference, ActReport, STAT_NAMES, variants,
};
use engine::metrics::{gesture_trajectories, motion_stats};

use super::shared::{SampleArgs, train_config};
use crate::progress::{StageBars, bar};
use engine::experiments::seeded_ablation::{
    EvaluationPlan, VariantResult, claims_table, evaluation_section, findings, measure_variant,
    per_seed_table, summary_table, tuning_section,
};

/// `rgvlmd eval ...` commands.
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// A recorded voice against the TTS saying the same words: beat consistency of the
    /// gestures (several seeds, time-shifted controls) and the features of the recording at
    /// two rates.
    Voice(Box<super::eval_voice::VoiceArgs>),
    /// Motion statistics (amplitude, velocity, jerk, average jerk, energy, range) of BVH files
    /// or of every .bvh in folders.
    Stats {
        /// BVH files or folders.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
    /// The conditioning ablation: none, film, additive, additive without the frame schedule,
    /// additive without the act head; writes REPORT_DIR/report.md with tables and heatmaps.
    Ablation(AblationArgs),
    /// Fit the act recogniser of `motion eval` on a packed corpus's training clips and save it
    /// (JSON), with its accuracy on the dev clips; the studio's A/B view judges motion with it.
    Recogniser {
        /// The packed HDF5 corpus.
        data: PathBuf,
        /// The recogniser file to write.
        #[arg(long)]
        out: PathBuf,
        /// Training windows (as many dev windows measure it).
        #[arg(long, default_value_t = 800)]
        windows: usize,
        /// Seed of the window draws.
        #[arg(long, default_value_t = 7)]
        seed: u64,
    },
}

/// The BVH files named, folders expanded (sorted).
fn bvh_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .with_context(|| format!("cannot read {}", input.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")))
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    if files.is_empty() {
        bail!("no .bvh files in {inputs:?}");
    }
    Ok(files)
}

/// The named variants out of `all`, in `all`'s order; every variant when `names` is empty.
/// An unknown name is an error that lists the known ones.
fn select_variants<T>(
    all: Vec<(&'static str, &'static str, T)>,
    names: &[String],
) -> Result<Vec<(&'static str, &'static str, T)>> {
    if let Some(unknown) = names.iter().find(|n| !all.iter().any(|(v, _, _)| v == n)) {
        let known: Vec<&str> = all.iter().map(|(v, _, _)| *v).collect();
        bail!(
            "--variants: unknown variant {unknown:?}; expected some of {}",
            known.join(", ")
        );
    }
    Ok(all
        .into_iter()
        .filter(|(v, _, _)| names.is_empty() || names.iter().any(|n| n == v))
        .collect())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn act_names() -> Vec<&'static str> {
    TeachingAct::ALL.iter().map(|a| a.name()).collect()
}

fn table_of(report: &ActReport, out: &mut String) {
    let _ = writeln!(out, "| act | {} |", STAT_NAMES.join(" | "));
    let _ = writeln!(out, "|---|{}", "---|".repeat(STAT_NAMES.len()));
    for (name, row) in act_names().iter().zip(&report.normalised) {
        let cells: Vec<String> = row
            .iter()
            .map(|v| {
                if v.is_finite() {
                    format!("{v:.2}")
                } else {
                    "-".into()
                }
            })
            .collect();
        let _ = writeln!(out, "| {name} | {} |", cells.join(" | "));
    }
}

fn confusion_of(report: &ActReport, out: &mut String) {
    let names = act_names();
    let _ = writeln!(out, "| requested \\ recognised | {} |", names.join(" | "));
    let _ = writeln!(out, "|---|{}", "---|".repeat(names.len()));
    for (name, row) in names.iter().zip(&report.confusion) {
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(out, "| {name} | {} |", cells.join(" | "));
    }
}

/// Trains a variant, or loads it when its file was made with the same config.
fn train_or_load(
    corpus: &engine::corpus::PackedCorpus,
    config: &TrainConfig,
    path: &Path,
    name: &str,
) -> Result<RapidMotion> {
    let device = default_device();
    if path.is_file() {
        let model = RapidMotion::load(path, &device)?;
        if model.meta.training == *config {
            println!("{name}: loaded {}", path.display());
            return Ok(model);
        }
        println!(
            "{name}: {} has another config; training again",
            path.display()
        );
    }
    let progress = bar(config.steps, &format!("train {name}"));
    let resume = engine::diffusion::train::checkpoint_dir(path)
        .join("state.json")
        .is_file();
    let control = RunControl {
        resume,
        path: engine::diffusion::train_path_for(&device),
        ..RunControl::default()
    };
    let outcome = train(corpus, config, path, control, &device, &mut |p| {
        progress.set_position(p.step as u64);
        progress.set_message(format!("loss {:.4}", p.loss));
    })
    .or_else(|e| match e {
        // A checkpoint of another config: start over.
        engine::diffusion::DiffusionError::Mismatch { .. } if resume => train(
            corpus,
            config,
            path,
            RunControl {
                path: engine::diffusion::train_path_for(&device),
                ..RunControl::default()
            },
            &device,
            &mut |p| {
                progress.set_position(p.step as u64);
            },
        ),
        e => Err(e),
    })?;
    progress.finish_and_clear();
    Ok(outcome.model)
}

/// Runs an `eval` command.
pub fn run(command: EvalCommand) -> Result<()> {
    match command {
        EvalCommand::Stats { inputs } => stats(&inputs),
        EvalCommand::Voice(args) => super::eval_voice::run(&args),
        EvalCommand::Ablation(args) => ablation(&args),
        EvalCommand::Recogniser {
            data,
            out,
            windows,
            seed,
        } => recogniser(&data, &out, windows, seed),
    }
}

/// `rgvlmd eval recogniser`: fits and writes the act recogniser of a corpus, windows as long
/// as the default training config's.
fn recogniser(data: &Path, out: &Path, windows: usize, seed: u64) -> Result<()> {
    let corpus = read_packed(data)?;
    let config = TrainConfig::default();
    let name = data.file_name().map_or_else(
        || data.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let saved = engine::experiments::eval::fit_recogniser(
        &corpus,
        &name,
        (config.length, config.seed_frames),
        windows,
        config.hold_out_every,
        seed,
    )?;
    engine::io::write_atomic(out, saved.to_json().as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    println!(
        "act recogniser: {} windows of {} frames from {}; dev accuracy {:.1}%; wrote {}",
        saved.windows,
        saved.window,
        saved.corpus,
        saved.held_out_accuracy * 100.0,
        out.display()
    );
    Ok(())
}

/// `rgvlmd eval stats`: one line of motion statistics per BVH file.
fn stats(inputs: &[PathBuf]) -> Result<()> {
    let files = bvh_files(inputs)?;
    println!(
        "{:<40} {:>7} {:>10} {:>9} {:>9} {:>11} {:>9} {:>7}",
        "file", "frames", "amplitude", "velocity", "jerk", "avg jerk", "energy", "range"
    );
    for file in files {
        let clip = engine::motion::read_bvh_file(&file)?;
        let roles = engine::motion::detect_family(clip.skeleton())
            .with_context(|| format!("{}: cannot measure", file.display()))?;
        let s = motion_stats(&gesture_trajectories(&clip, &roles), clip.fps());
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        println!(
            "{name:<40} {:>7} {:>10.5} {:>9.4} {:>9.2} {:>11.2} {:>9.4} {:>7.4}",
            s.frames, s.amplitude, s.velocity, s.jerk, s.average_jerk, s.energy, s.range
        );
    }
    println!("units: body sizes (hips to head at rest); velocity /s, jerk /s^3, energy /s^2");
    Ok(())
}

/// The flags of `rgvlmd eval ablation`, gathered for its steps.
#[derive(Debug, clap::Args)]
pub struct AblationArgs {
    /// The packed corpus.
    #[arg(long)]
    pub data: PathBuf,
    /// Report folder (the trained variants go to its `models/`).
    #[arg(long)]
    pub out: PathBuf,
    /// Base training config (default: assets/config/rapid_motion.toml's values).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Training steps of every variant (default: the config's).
    #[arg(long)]
    pub train_steps: Option<usize>,
    /// Variants to train or load and measure, comma-separated (default: all five).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    /// Generated clips per act and variant.
    #[arg(long, default_value_t = 8)]
    pub clips_per_act: usize,
    /// Two-act scheduled clips per variant (per-frame accuracy).
    #[arg(long, default_value_t = 16)]
    pub scheduled_clips: usize,
    /// Frames at the start of each clip left out of the motion statistics (the blend out
    /// of the seed's act; 15 = 0.5 s).
    #[arg(long, default_value_t = AblationOptions::default().settle_frames)]
    pub settle_frames: usize,
    /// Seconds generated per clip after the seed, window after window (the statistics of
    /// a style over one 4-s window depend much on the words it happens to hold).
    #[arg(long, default_value_t = AblationOptions::default().clip_seconds)]
    pub clip_seconds: f64,
    /// The split generated for: dev (tuning) or test (the final report).
    #[arg(long, default_value = "dev")]
    pub split: String,
    /// Training seeds per variant: the config's seed and the ones after it; every figure is
    /// pooled over them, with intervals over clips and seeds.
    #[arg(long, default_value_t = 1)]
    pub seeds: usize,
    /// Clips per seed of each setting of the evaluation measures (`motion eval`'s, both
    /// protocols, filter on and off); 0 leaves them out.
    #[arg(long, default_value_t = 256)]
    pub eval_clips: usize,
    /// Dev clips per setting with which every seed of every variant has its guidance and
    /// smoothing tuned (the rule of `motion tune`) before it is measured; 0 samples every
    /// variant at the sampling flags below.
    #[arg(long, default_value_t = 0)]
    pub tune_clips: usize,
    /// How every variant is sampled.
    #[command(flatten)]
    pub sample: SampleArgs,
}

/// `rgvlmd eval ablation`: trains or loads every seed of the variants, measures each against
/// the corpus reference and writes the report.
fn ablation(args: &AblationArgs) -> Result<()> {
    if !(args.clip_seconds.is_finite() && args.clip_seconds > 0.0) {
        bail!(
            "--clip-seconds must be a positive number of seconds, got {}",
            args.clip_seconds
        );
    }
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let split = engine::corpus::Split::parse(&args.split)
        .with_context(|| format!("--split {:?}: expected dev or test", args.split))?;
    let base = train_config(args.config.as_deref(), args.train_steps, None, None, None)?;
    let selected = select_variants(variants(&base), &args.variants)?;
    let corpus = read_packed(&args.data)?;
    let models_dir = args.out.join("models");
    std::fs::create_dir_all(&models_dir)
        .with_context(|| format!("cannot create {}", models_dir.display()))?;
    let mut trained = Vec::new();
    for (name, what, cfg) in selected {
        let mut models = Vec::new();
        for k in 0..args.seeds as u64 {
            let cfg = TrainConfig {
                seed: base.seed + k,
                ..cfg.clone()
            };
            let path = models_dir.join(format!("{name}.seed{}.safetensors", cfg.seed));
            models.push(train_or_load(&corpus, &cfg, &path, name)?);
        }
        trained.push((name, what, models));
    }
    let options = AblationOptions {
        clips_per_act: args.clips_per_act,
        scheduled_clips: args.scheduled_clips,
        settle_frames: args.settle_frames,
        clip_seconds: args.clip_seconds,
        sample: args.sample.options(),
        split,
        ..AblationOptions::default()
    };
    let plan = EvaluationPlan {
        clips: args.eval_clips,
        sample: args.sample.options(),
        split,
        tune_clips: args.tune_clips,
    };
    let reference = AblationReference::new(&trained[0].2[0], &corpus, &options)?;
    let started = std::time::Instant::now();
    let mut results = Vec::new();
    let mut bars = StageBars::default();
    for (name, what, models) in &trained {
        results.push(measure_variant(
            (name, what),
            models,
            &reference,
            &corpus,
            (&options, &plan),
            &mut bars,
        )?);
    }
    let command = reproduce_command(args, &base);
    let text = write_report(
        &args.out,
        &args.data,
        (&base, &options, &plan),
        &reference,
        &results,
        &command,
    )?;
    print!("{text}");
    println!(
        "measured in {:.1} s; wrote {}",
        started.elapsed().as_secs_f64(),
        args.out.join("report.md").display()
    );
    Ok(())
}

/// The command line that reproduces the ablation, every default written out.
fn reproduce_command(args: &AblationArgs, base: &TrainConfig) -> String {
    let mut command = format!(
        "rgvlmd eval ablation --data {} --out {}",
        args.data.display(),
        args.out.display()
    );
    if let Some(c) = &args.config {
        let _ = write!(command, " --config {}", c.display());
    }
    let _ = write!(
        command,
        " --split {} --seeds {} --eval-clips {} --tune-clips {} --train-steps {} \
         --clips-per-act {} --scheduled-clips {} --settle-frames {} --clip-seconds {}{}",
        args.split,
        args.seeds,
        args.eval_clips,
        args.tune_clips,
        base.steps,
        args.clips_per_act,
        args.scheduled_clips,
        args.settle_frames,
        args.clip_seconds,
        args.sample.flags()
    );
    if !args.variants.is_empty() {
        let _ = write!(command, " --variants {}", args.variants.join(","));
    }
    command
}

/// Writes `OUT/report.md` (and the distance heatmaps beside it) and returns its text.
fn write_report(
    out: &Path,
    data: &Path,
    (base, options, plan): (&TrainConfig, &AblationOptions, &EvaluationPlan),
    reference: &AblationReference,
    results: &[VariantResult],
    command: &str,
) -> Result<String> {
    let corpus = &reference.corpus;
    let mut r = String::new();
    let _ = writeln!(r, "# RAPID-Motion conditioning ablation\n");
    let _ = writeln!(r, "{}", claims_table(results, corpus));
    let _ = writeln!(r, "{}", method_paragraph(data, base, options, reference));
    if plan.tune_clips > 0 {
        let _ = writeln!(
            r,
            "Guidance and filter width above are where each seed's dev tuning starts from; every seed is measured at its own tuned setting (see \"Sampling settings, tuned on dev\").\n"
        );
    }
    let seeds: Vec<String> = results
        .first()
        .map(|v| v.seeds.iter().map(u64::to_string).collect())
        .unwrap_or_default();
    let _ = writeln!(
        r,
        "Split: {}. Training seeds per variant: {} ({}). Intervals are 95% percentile bootstrap intervals that draw seeds with replacement and then clips within each drawn seed; the Hellinger distances give the lowest and highest seed's instead (a histogram distance is not a mean over clips).\n",
        options.split,
        seeds.len(),
        seeds.join(", ")
    );
    tuning_section(&mut r, results, plan);
    let _ = writeln!(r, "## Act statistics, separation and recognition\n");
    summary_table(&mut r, corpus, results);
    let merged: Vec<(&str, &str, ActReport)> = results
        .iter()
        .map(|v| (v.name, v.what, v.merged.clone()))
        .collect();
    let _ = writeln!(
        r,
        "\n## Findings (means over the seeds)\n\n{}",
        findings(&merged)
    );
    evaluation_section(&mut r, results, plan);
    let _ = writeln!(r, "## Every training seed\n");
    per_seed_table(&mut r, results);
    let _ = writeln!(r);
    let max_distance = merged
        .iter()
        .map(|(_, _, rep)| &rep.distances)
        .chain(std::iter::once(&corpus.distances))
        .flatten()
        .flatten()
        .copied()
        .fold(0.0, f64::max);
    let mut sections = vec![("corpus", "the corpus windows the variants continue", corpus)];
    sections.extend(merged.iter().map(|(n, w, rep)| (*n, *w, rep)));
    for (name, what, rep) in sections {
        variant_section(&mut r, out, name, what, rep, max_distance)?;
    }
    let _ = writeln!(
        r,
        "## Reproduce\n\n```sh\nrgvlmd corpus synth --out beat/ --clips 1200 --seed 1 --styles v2   # the corpus, if data.h5 is the procedural one (v1: the first corpus)\nrgvlmd corpus pack beat/ --out data.h5\n{command}\n```"
    );
    engine::io::write_atomic(&out.join("report.md"), r.as_bytes())
        .with_context(|| format!("cannot write {}", out.join("report.md").display()))?;
    Ok(r)
}

/// How every variant was trained, sampled and measured (the report's first paragraph).
fn method_paragraph(
    data: &Path,
    base: &TrainConfig,
    options: &AblationOptions,
    reference: &AblationReference,
) -> String {
    format!(
        "Every variant: {} training steps of {} windows on `{}` (d = {}, {} blocks), sampled with \
         {} DDIM steps, guidance {}, act scales {} (clip) and {} (frame; a scale a variant was \
         trained at 0 stays 0) and a {}-frame temporal filter on the same held-out speech: {} \
         clips per act and {} scheduled two-act clips, each {} s after a {}-frame seed, \
         generated window after window. Statistics are measured on world joint positions (arms, hands, \
         neck, head relative to the pelvis, in body sizes), leaving out the first {} frames of \
         every clip (the blend out of the seed prefix, which comes from a window of another \
         act; the corpus windows are trimmed alike); the separation over the whole clip is \
         given beside.\n",
        base.steps,
        base.batch,
        data.display(),
        base.network.d_model,
        base.network.layers,
        options.sample.steps,
        options.sample.guidance,
        opt(options.sample.lambda_c.map(f64::from), 1),
        opt(options.sample.lambda_f.map(f64::from), 1),
        options.sample.smoothing,
        options.clips_per_act,
        options.scheduled_clips,
        options.clip_seconds,
        reference.seed_frames,
        options.settle_frames
    )
}

/// One variant's section: its per-act table, its distance heatmap (written as a PNG beside
/// the report) and its confusion matrix.
fn variant_section(
    r: &mut String,
    out: &Path,
    name: &str,
    what: &str,
    rep: &ActReport,
    max_distance: f64,
) -> Result<()> {
    let _ = writeln!(r, "## {name}: {what}\n");
    let _ = writeln!(
        r,
        "Per-act statistics, each column divided by its maximum over the acts:\n"
    );
    table_of(rep, r);
    let png = format!("distances_{name}.png");
    let names = act_names();
    let title = format!("{name}: distances between acts");
    crate::render::frames::save_png(
        &crate::plot::heatmap(
            &rep.distances,
            &names,
            max_distance,
            &title,
            "distance (normalised statistics)",
        )?,
        &out.join(&png),
    )?;
    let _ = writeln!(
        r,
        "\nDistances between acts on those statistics (rows and columns: {}; white 0, dark {:.2}):\n\n![{name} distances]({png})\n",
        act_names().join(", "),
        max_distance
    );
    if !rep.confusion.is_empty() {
        let _ = writeln!(
            r,
            "Act recognition (clip-level recogniser trained on the corpus):\n"
        );
        confusion_of(rep, r);
        let _ = writeln!(r);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_are_chosen_by_name_in_the_ablations_order() {
        let all = vec![("none", "", 0), ("film", "", 1), ("additive", "", 2)];
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let picked = select_variants(all.clone(), &names(&["additive", "none"])).unwrap();
        assert_eq!(
            picked.iter().map(|v| v.0).collect::<Vec<_>>(),
            ["none", "additive"]
        );
        assert_eq!(select_variants(all.clone(), &[]).unwrap().len(), 3);
        let err = select_variants(all, &names(&["none", "adative"]))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("\"adative\"") && err.contains("none, film, additive"),
            "{err}"
        );
    }
}
