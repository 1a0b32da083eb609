//! `rgvlmd motion eval A B C`: the figures of several trained models of one design (training
//! seeds), each measured on the same windows, then pooled with intervals that resample seeds
//! and clips within them (`engine::experiments::pooled`), as issue 48's acceptance reads them.

use anyhow::{Result, bail};
use engine::acts::TeachingAct;
use engine::corpus::PackedCorpus;
use engine::diffusion::RapidMotion;
use engine::experiments::EvalOptions;
use engine::experiments::eval::{EvalClips, EvalReport, measure_clips};
use engine::experiments::pooled::{PooledEval, pool_evaluations};
use std::path::PathBuf;

use crate::progress::bar;

/// Measures every model on `corpus`, prints one line a model and the pooled figures.
pub fn eval_seeds(
    models: &[(PathBuf, RapidMotion)],
    corpus: &PackedCorpus,
    options: &EvalOptions,
) -> Result<()> {
    let Some((_, first)) = models.first() else {
        bail!("no model to evaluate");
    };
    for (path, model) in models {
        if (model.meta.length, model.meta.seed_frames)
            != (first.meta.length, first.meta.seed_frames)
        {
            bail!(
                "{}: windows of {} + {} frames, where {} has {} + {}: seeds of one design are measured on the same windows",
                path.display(),
                model.meta.seed_frames,
                model.meta.length,
                models[0].0.display(),
                first.meta.seed_frames,
                first.meta.length
            );
        }
    }
    let mut runs: Vec<EvalClips> = Vec::with_capacity(models.len());
    for (i, (path, model)) in models.iter().enumerate() {
        let progress = bar(
            options.clips,
            &format!("seed {} of {}", i + 1, models.len()),
        );
        let clips = measure_clips(model, corpus, options, &mut |k, _| {
            progress.set_position(k as u64)
        })?;
        progress.finish_and_clear();
        println!("{}", seed_line(path, &EvalReport::of(&clips, options.seed)));
        runs.push(clips);
    }
    let pooled = pool_evaluations(&runs, options.seed)
        .ok_or_else(|| anyhow::anyhow!("no evaluation to pool"))?;
    print_pooled(&pooled);
    Ok(())
}

/// One model's figures in a line.
fn seed_line(path: &std::path::Path, r: &EvalReport) -> String {
    let nao = r.nao.as_ref().map_or(String::new(), |n| {
        format!(", NAO judge {:.1}%", 100.0 * n.accuracy)
    });
    let strokes = r.speed_energy.as_ref().map_or(String::new(), |s| {
        format!(", strokes r {:.3}", s.generated.0)
    });
    let fgd = r
        .fgd
        .map_or(String::new(), |(g, _)| format!(", FGD {g:.2}"));
    format!(
        "{}: act recognised {:.1}%{nao}, jerk ratio {:.2}{strokes}{fgd}",
        path.display(),
        100.0 * r.act_accuracy,
        r.jerk_ratio()
    )
}

/// Each act's share of (clips, recognised) as `name share%`, or `name hit/n (share%)` with
/// the counts, in the acts' order.
pub(super) fn by_act(per_act: &[(usize, usize)], counts: bool) -> String {
    TeachingAct::ALL
        .iter()
        .zip(per_act)
        .map(|(act, (n, hit))| {
            let share = 100.0 * *hit as f64 / (*n).max(1) as f64;
            if counts {
                format!("{} {hit}/{n} ({share:.1}%)", act.name())
            } else {
                format!("{} {share:.1}%", act.name())
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The pooled figures, each with its interval over seeds and clips.
fn print_pooled(p: &PooledEval) {
    println!(
        "pooled over {} seeds of {} clips (95% intervals resample seeds, then clips):",
        p.seeds, p.clips
    );
    println!(
        "requested act recognised: {} (the recogniser on the corpus windows: {:.1}%); by act: {}",
        p.act.percent(),
        100.0 * p.corpus_accuracy,
        by_act(&p.per_act, false)
    );
    println!(
        "requested act recognised by the dynamics-only recogniser: {}",
        p.dynamics.percent()
    );
    if let Some(nao) = &p.nao {
        println!(
            "requested act recognised on NAO's delivered joint angles: {} (the NAO judge on the retargeted corpus windows: {:.1}%); by act: {}",
            nao.act.percent(),
            100.0 * nao.corpus_accuracy,
            by_act(&nao.per_act, false)
        );
        println!(
            "the NAO judge on the corpus windows by their own act: {}",
            by_act(&nao.corpus_per_act, false)
        );
    }
    println!(
        "jerk ratio: {} (generated {:.1}, corpus windows {:.1}; clip by clip, log jerk against its corpus window's r {:.3})",
        p.jerk_ratio.show(2),
        p.jerk_means.0,
        p.jerk_means.1,
        p.jerk_follows
    );
    println!("beat margin: {}", p.beat_margin.show(3));
    if let Some(s) = &p.strokes {
        println!(
            "gesture speed against the speech's energy, Pearson r at the corpus's peak lag ({:+.1} s): generated {}, against another clip's speech {}, corpus {:.3}",
            s.lag,
            s.generated.show(3),
            s.mismatched.show(3),
            s.corpus
        );
    }
    if let (Some(fgd), Some(floor)) = (p.fgd, p.fgd_floor) {
        println!("FGD: {} (floor {floor:.2})", fgd.show(2));
    }
    println!(
        "diversity: {} (corpus {:.3})",
        p.diversity.show(3),
        p.corpus_diversity
    );
}
