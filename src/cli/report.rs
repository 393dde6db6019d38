//! `bedload report SWEEP_DIR`: the validation report (docs/validation.md's
//! generated section) from a sweep's runs.

use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};
use bedload::analysis::aggregate::validation::{self, ReportInput};
use bedload::analysis::{self, Summary};
use clap::Args;

use super::commands::{input, AnalysisArgs};

/// `bedload report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Sweep directory (one run directory per label, as `bedload sweep` writes)
    sweep_dir: PathBuf,
    /// Directory for the tables, figures, re-analyses and report.md
    /// [default: SWEEP_DIR/report]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Re-analyse every run (into OUT/run-LABEL, with its readings table)
    /// instead of reading SWEEP_DIR/LABEL/analysis/summary.json; needed for
    /// runs analysed before the intervals existed
    #[arg(long)]
    analyze: bool,
    /// Replace the generated section of this Markdown file (between its
    /// BEGIN and END markers) with the report
    #[arg(long, value_name = "FILE")]
    doc: Option<PathBuf>,
    /// Copy the report's figures and tables into DIR (linked from --doc)
    #[arg(long, value_name = "DIR", requires = "doc")]
    assets: Option<PathBuf>,
    #[command(flatten)]
    analysis: AnalysisArgs,
}

/// The paper's run order first, then the others by name.
fn run_labels(sweep: &Path) -> Result<Vec<String>> {
    let mut v: Vec<String> = std::fs::read_dir(sweep)
        .with_context(|| format!("cannot read {}", sweep.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("manifest.json").is_file())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .collect();
    let order = ["1", "2", "3", "3a", "3b", "4", "5", "6", "7"];
    let key = |l: &String| {
        (
            order.iter().position(|o| o == l).unwrap_or(order.len()),
            l.clone(),
        )
    };
    v.sort_by_key(key);
    Ok(v)
}

/// `to` relative to the directory `from` (both made absolute, with `..`
/// resolved where they exist).
fn relative(to: &Path, from: &Path) -> PathBuf {
    let abs = |p: &Path| {
        std::fs::canonicalize(p)
            .or_else(|_| std::path::absolute(p))
            .unwrap_or_else(|_| p.to_path_buf())
    };
    let (to, from) = (abs(to), abs(from));
    let t: Vec<Component> = to.components().collect();
    let f: Vec<Component> = from.components().collect();
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut r = PathBuf::new();
    for _ in common..f.len() {
        r.push("..");
    }
    for c in &t[common..] {
        r.push(c);
    }
    r
}

/// `bedload report SWEEP_DIR`.
pub fn report(a: ReportArgs) -> Result<()> {
    let params = a.analysis.params()?;
    if !a.sweep_dir.is_dir() {
        return Err(input(format!(
            "sweep directory {} does not exist",
            a.sweep_dir.display()
        )));
    }
    let out = a.out.clone().unwrap_or_else(|| a.sweep_dir.join("report"));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let labels = run_labels(&a.sweep_dir)?;
    if labels.is_empty() {
        return Err(input(format!(
            "{} holds no run directories (none with a manifest.json)",
            a.sweep_dir.display()
        )));
    }
    let mut summaries: Vec<(String, Summary)> = Vec::new();
    let mut readings = Vec::new();
    let mut run_out = Vec::new();
    for l in &labels {
        let dir = a.sweep_dir.join(l);
        // an unfinished run (still running, interrupted or failed) would
        // enter the tables and fits with a shorter window than it names
        match bedload::io::rundir::run_status(&dir) {
            Ok(Some(bedload::io::rundir::Status::Finished)) => {}
            Ok(Some(st)) => {
                eprintln!("warning: run {l} left out: it is {st}, not finished");
                continue;
            }
            Ok(None) => {
                eprintln!("warning: run {l} left out: its manifest records no status");
                continue;
            }
            Err(e) => {
                eprintln!("warning: run {l} left out: {e:#}");
                continue;
            }
        }
        let (s, rdir) = if a.analyze {
            super::commands::check_run_dir(&dir)?;
            let rdir = out.join(format!("run-{l}"));
            eprintln!("analysing run {l} into {}", rdir.display());
            let run = analysis::RunData::load(&dir)?;
            let s = analysis::analyze_data_to(&run, &params, &rdir)
                .with_context(|| format!("analysis of {}", dir.display()))?;
            let rows = analysis::readings::readings(&run, &params)
                .with_context(|| format!("readings of {}", dir.display()))?;
            analysis::readings::write_readings(&rows, &rdir)?;
            (s, rdir)
        } else {
            let rdir = dir.join("analysis");
            match Summary::load(&rdir.join("summary.json")) {
                Ok(s) => (s, rdir),
                Err(e) => {
                    eprintln!("warning: run {l} left out: {e:#} (`--analyze` analyses it)");
                    continue;
                }
            }
        };
        if let Ok(t) = std::fs::read_to_string(rdir.join("readings.md")) {
            readings.push((l.clone(), t));
        }
        run_out.push((l.clone(), rdir));
        summaries.push((l.clone(), s));
    }
    if summaries.is_empty() {
        return Err(input("no run of the sweep has an analysis: pass --analyze"));
    }
    let agg = analysis::aggregate_with(&summaries, &out, &Default::default())?;

    // the figures: (caption, file)
    let fig_run = run_out
        .iter()
        .find(|(l, _)| l == "3")
        .or(run_out.first())
        .cloned();
    let mut figs: Vec<(String, PathBuf)> = Vec::new();
    let per_run = |f: &str, cap: &str| {
        fig_run
            .as_ref()
            .map(|(l, d)| (format!("{cap}, run {l}"), d.join(f)))
    };
    figs.extend(per_run("fig3a_q_star.png", "Fig. 3a: q* against time"));
    for (f, cap) in [
        (
            "fig4a_q23_vs_tau.png",
            "Fig. 4a: q*^(2/3) against tau* with the eq. 15 line",
        ),
        (
            "fig4b_q_vs_tau.png",
            "Fig. 4b: q* against tau* with the published relations",
        ),
    ] {
        figs.push((cap.into(), out.join(f)));
    }
    figs.extend(per_run(
        "fig6_bed_heights.png",
        "Fig. 6: bed-height distribution with the Gaussian fit",
    ));
    figs.push((
        "Fig. 7: s_eta against tau*, eq. 18".into(),
        out.join("fig7_s_eta_vs_tau.png"),
    ));
    figs.extend(per_run(
        "fig8_entrainment.png",
        "Fig. 8: entrainment heights with the Gaussian and Laplace fits",
    ));
    figs.push((
        "Fig. 9: entrainment statistics against the excess stress".into(),
        out.join("fig9_entrainment_vs_excess.png"),
    ));
    figs.retain(|(_, p)| p.is_file());

    // where the links point: the assets (copied) beside --doc, else OUT
    let link_base = a
        .doc
        .as_ref()
        .and_then(|d| d.parent())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| out.clone());
    let link_base = if link_base.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        link_base
    };
    let mut figures = Vec::new();
    for (cap, p) in &figs {
        let target = match &a.assets {
            Some(dir) => {
                let name = p.file_name().map(PathBuf::from).unwrap_or_default();
                let name = match fig_run.as_ref() {
                    Some((l, d)) if p.starts_with(d) => {
                        PathBuf::from(format!("run-{l}-{}", name.display()))
                    }
                    _ => name,
                };
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
                let t = dir.join(name);
                std::fs::copy(p, &t).with_context(|| format!("cannot copy {}", p.display()))?;
                t
            }
            None => p.clone(),
        };
        figures.push((
            cap.clone(),
            relative(&target, &link_base).display().to_string(),
        ));
    }
    if let Some(dir) = &a.assets {
        for f in [
            "table3.md",
            "table3.csv",
            "table4.md",
            "table4.csv",
            "aggregate.json",
        ] {
            std::fs::copy(out.join(f), dir.join(f)).with_context(|| format!("cannot copy {f}"))?;
        }
        for (l, d) in &run_out {
            let p = d.join("summary.json");
            if p.is_file() {
                std::fs::copy(&p, dir.join(format!("run-{l}-summary.json")))?;
            }
        }
    }

    let command = format!(
        "bedload report {}{}",
        a.sweep_dir.display(),
        if a.analyze { " --analyze" } else { "" }
    );
    let sweep_shown = a.sweep_dir.display().to_string();
    let md = validation::report_markdown(&ReportInput {
        sweep: &sweep_shown,
        command: &command,
        summaries: &summaries,
        agg: &agg,
        figures,
        readings,
    });
    let rp = out.join("report.md");
    std::fs::write(&rp, &md).with_context(|| format!("cannot write {}", rp.display()))?;
    if let Some(doc) = &a.doc {
        let text = std::fs::read_to_string(doc)
            .with_context(|| format!("cannot read {}", doc.display()))?;
        let new =
            validation::splice(&text, &md).map_err(|e| input(format!("{}: {e}", doc.display())))?;
        std::fs::write(doc, new).with_context(|| format!("cannot write {}", doc.display()))?;
        println!("wrote the generated section of {}", doc.display());
    }
    println!("wrote {} ({} runs)", rp.display(), summaries.len());
    Ok(())
}
