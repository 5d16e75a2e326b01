//! The `spectral_resolution` stage: mean and max ΔE00 of a ColorChecker under each
//! illuminant for each bin count and range, against exact integration, with the per-path
//! cost of carrying N bins; written as `report/spectral_resolution.{json,svg,html}`.

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use anyhow::Context as _;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::Planner;
use crate::spectrum::bins::{combine, BoxBins};
use crate::spectrum::resolution::binned_error;
use crate::spectrum::{ChartSet, Observer, Spectrum};
use crate::stage::{Stage, StageContext};

/// Everything the study depends on, resolved at plan time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyParams {
    /// Which chart (named in the table).
    pub chart: ChartSet,
    /// The 24 reflectances `(patch name, reflectance)`, so the key covers their values.
    pub patches: Vec<(String, Spectrum)>,
    /// The observer.
    pub observer: Observer,
    /// `(name, spectrum)` of each illuminant.
    pub illuminants: Vec<(String, Spectrum)>,
    /// Bin counts.
    pub bins: Vec<usize>,
    /// Ranges `(lo, hi)` nm.
    pub ranges: Vec<(f64, f64)>,
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Illuminant name.
    pub illuminant: String,
    /// Range covered (nm).
    pub range_nm: (f64, f64),
    /// N.
    pub bins: usize,
    /// Bin width (nm).
    pub bin_width_nm: f64,
    /// Mean ΔE00 over the patches.
    pub mean_de00: f64,
    /// Max ΔE00.
    pub max_de00: f64,
    /// The patch with the max.
    pub worst_patch: String,
    /// ΔE00 of the binned perfect white.
    pub white_de00: f64,
    /// Measured cost of one 4-bounce path carrying N bins (multiply along the path, convert
    /// to XYZ), in ns.
    pub ns_per_path: f64,
}

/// The stage.
pub struct SpectralResolution {
    params: StudyParams,
}

/// Paths per timed batch, and batches per row (the fastest batch is kept: the machine is
/// shared, and other work only ever adds time).
const TIMED_PATHS: usize = 4_000;
const TIMED_BATCHES: usize = 5;

/// Measures ns per path for N-bin transport: a path from the light over 4 surfaces, each a
/// component-wise multiply of N values, then the N × 3 conversion to XYZ. The minimum over
/// [`TIMED_BATCHES`] batches of [`TIMED_PATHS`] paths.
fn time_per_path(bins: BoxBins, light: &Spectrum, patches: &[(String, Spectrum)], observer: Observer) -> f64 {
    let cmf = observer.cmf();
    let w = bins.weights([&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
    let emit = bins.averages(light);
    let albedo: Vec<Vec<f64>> = patches.iter().map(|(_, r)| bins.averages(r)).collect();
    let mut carried = vec![0.0; bins.len()];
    let mut total = [0.0; 3];
    let mut best = f64::INFINITY;
    for _ in 0..TIMED_BATCHES {
        let start = Instant::now();
        for p in 0..TIMED_PATHS {
            carried.copy_from_slice(&emit);
            for bounce in 0..4 {
                let a = &albedo[(p + 7 * bounce) % albedo.len()];
                carried.iter_mut().zip(a).for_each(|(c, a)| *c *= a);
            }
            let xyz = combine(black_box(&carried), &w);
            total.iter_mut().zip(xyz).for_each(|(t, v)| *t += v);
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    black_box(total);
    best * 1e9 / TIMED_PATHS as f64
}

impl SpectralResolution {
    /// The study's rows, in illuminant × range × bins order.
    pub fn rows(&self) -> anyhow::Result<Vec<Row>> {
        let p = &self.params;
        let refl: Vec<&Spectrum> = p.patches.iter().map(|(_, s)| s).collect();
        let mut rows = Vec::new();
        for (name, light) in &p.illuminants {
            for &(lo, hi) in &p.ranges {
                for &n in &p.bins {
                    let bins = BoxBins::new(lo, hi, n)?;
                    let e = binned_error(&refl, light, p.observer, bins).with_context(|| format!("illuminant {name}"))?;
                    rows.push(Row {
                        illuminant: name.clone(),
                        range_nm: (lo, hi),
                        bins: n,
                        bin_width_nm: bins.width(),
                        mean_de00: e.mean,
                        max_de00: e.max,
                        worst_patch: p.patches[e.worst].0.clone(),
                        white_de00: e.white,
                        ns_per_path: time_per_path(bins, light, &p.patches, p.observer),
                    });
                }
            }
        }
        Ok(rows)
    }
}

/// The HTML fragment: one table.
fn html_table(rows: &[Row], chart: ChartSet) -> String {
    let mut h = format!(
        "<table class=\"spectral-resolution\">\n<caption>N-bin representation vs exact integration: ΔE00 of the 24 {chart:?} patches (Lab against the exact white)</caption>\n<tr><th>illuminant</th><th>range (nm)</th><th>N</th><th>bin width (nm)</th><th>mean ΔE00</th><th>max ΔE00</th><th>worst patch</th><th>white ΔE00</th><th>ns / path</th></tr>\n"
    );
    for r in rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}–{}</td><td>{}</td><td>{:.1}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td><td>{:.3}</td><td>{:.0}</td></tr>",
            r.illuminant, r.range_nm.0, r.range_nm.1, r.bins, r.bin_width_nm, r.mean_de00, r.max_de00, r.worst_patch, r.white_de00, r.ns_per_path
        );
    }
    h.push_str("</table>\n");
    h
}

/// The SVG plot: mean (solid) and max (dashed points) ΔE00 against N, log–log, one colour
/// per illuminant × range.
fn svg_plot(rows: &[Row], path: &std::path::Path) -> anyhow::Result<()> {
    let positive = |v: f64| v.max(1e-4);
    let n_max = rows.iter().map(|r| r.bins).max().unwrap_or(100) as f64;
    let e_max = rows.iter().map(|r| positive(r.max_de00)).fold(1e-3, f64::max);
    let e_min = rows.iter().map(|r| positive(r.mean_de00)).fold(e_max, f64::min);
    let root = SVGBackend::new(path, (760, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Colour error of N box bins vs exact integration", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((2f64..n_max * 1.25).log_scale(), (e_min * 0.5..e_max * 2.0).log_scale())?;
    chart.configure_mesh().x_desc("bins N").y_desc("ΔE00 (mean: line, max: dots)").draw()?;
    let mut series: Vec<(String, (f64, f64))> = Vec::new();
    for r in rows {
        if !series.iter().any(|(n, rg)| *n == r.illuminant && *rg == r.range_nm) {
            series.push((r.illuminant.clone(), r.range_nm));
        }
    }
    for (i, (name, range)) in series.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let pts: Vec<&Row> = rows.iter().filter(|r| &r.illuminant == name && r.range_nm == *range).collect();
        chart
            .draw_series(LineSeries::new(pts.iter().map(|r| (r.bins as f64, positive(r.mean_de00))), colour.stroke_width(2)))?
            .label(format!("{name}, {}–{} nm", range.0, range.1))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        chart.draw_series(pts.iter().map(|r| Circle::new((r.bins as f64, positive(r.max_de00)), 3, colour.filled())))?;
    }
    chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

impl Stage for SpectralResolution {
    fn kind(&self) -> &'static str {
        "spectral_resolution"
    }

    fn version(&self) -> u32 {
        1
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("study parameters serialise")
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let rows = self.rows()?;
        let report = ctx.out_dir().join("report");
        std::fs::create_dir_all(&report).with_context(|| format!("creating {}", report.display()))?;
        ctx.write_json("report/spectral_resolution.json", &rows)?;
        let html = report.join("spectral_resolution.html");
        std::fs::write(&html, html_table(&rows, self.params.chart)).with_context(|| format!("writing {}", html.display()))?;
        svg_plot(&rows, &report.join("spectral_resolution.svg")).context("drawing report/spectral_resolution.svg")?;
        if let Some(worst) = rows.iter().max_by(|a, b| a.max_de00.total_cmp(&b.max_de00)) {
            ctx.set_meta("worst_max_de00", worst.max_de00);
        }
        ctx.set_meta("rows", rows.len());
        ctx.set_meta("build", if cfg!(debug_assertions) { "debug" } else { "release" });
        Ok(())
    }
}

/// Plans the study if the manifest has a `spectral_resolution:` section: resolves the named
/// illuminants and checks bin counts and ranges, pointing at the manifest on error.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let Some(s) = &p.manifest.spectral_resolution else { return Ok(()) };
    let at = |l: &serde_saphyr::Location| format!("line {}, column {}", l.line(), l.column());
    if s.illuminants.is_empty() || s.bins.is_empty() || s.ranges.is_empty() {
        anyhow::bail!("spectral_resolution: `illuminants`, `bins` and `ranges` each need one entry at least");
    }
    let mut illuminants = Vec::new();
    for name in &s.illuminants {
        let spectrum = p.spectrum(&name.value).with_context(|| format!("spectral_resolution: illuminant at {}", at(&name.referenced)))?;
        illuminants.push((name.value.clone(), spectrum));
    }
    let mut ranges = Vec::new();
    for r in &s.ranges {
        let [lo, hi] = r.value;
        let n = s.bins[0].value.max(1);
        BoxBins::new(lo, hi, n).with_context(|| format!("spectral_resolution: range at {}", at(&r.referenced)))?;
        ranges.push((lo, hi));
    }
    for b in &s.bins {
        if b.value == 0 {
            anyhow::bail!("spectral_resolution: bins at {}: 0 bins; use 1 or more", at(&b.referenced));
        }
    }
    let params = StudyParams {
        chart: s.chart,
        patches: s.chart.patches().iter().map(|p| (p.name.clone(), p.reflectance.clone())).collect(),
        observer: s.observer,
        illuminants,
        bins: s.bins.iter().map(|b| b.value).collect(),
        ranges,
    };
    p.add("spectral_resolution", Box::new(SpectralResolution { params }), vec![]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::blackbody::cie_a_spectrum;

    fn study(bins: Vec<usize>, ranges: Vec<(f64, f64)>) -> SpectralResolution {
        SpectralResolution {
            params: StudyParams {
                chart: ChartSet::Ohta,
                patches: ChartSet::Ohta.patches().iter().map(|p| (p.name.clone(), p.reflectance.clone())).collect(),
                observer: Observer::Cie1931TwoDegree,
                illuminants: vec![("A".into(), cie_a_spectrum())],
                bins,
                ranges,
            },
        }
    }

    #[test]
    fn run_writes_the_report_files() {
        let dir = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(Default::default(), dir.path().to_path_buf(), indicatif::ProgressBar::hidden());
        study(vec![3, 9, 32], vec![(380.0, 780.0), (400.0, 700.0)]).run(&mut ctx).unwrap();
        let rows: Vec<Row> = serde_json::from_slice(&std::fs::read(dir.path().join("report/spectral_resolution.json")).unwrap()).unwrap();
        assert_eq!(rows.len(), 6);
        let nine = rows.iter().find(|r| r.bins == 9 && r.range_nm == (380.0, 780.0)).unwrap();
        assert!((nine.mean_de00 / 1.23 - 1.0).abs() < 0.1 && nine.ns_per_path > 0.0);
        let svg = std::fs::read_to_string(dir.path().join("report/spectral_resolution.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("A, 380–780 nm"), "{}", &svg[..200.min(svg.len())]);
        let html = std::fs::read_to_string(dir.path().join("report/spectral_resolution.html")).unwrap();
        assert_eq!(html.matches("<tr>").count(), 7);
        assert_eq!(ctx.meta()["rows"], 6);
    }

    fn plan_yaml(yaml: &str) -> anyhow::Result<crate::dag::PlanBuilder> {
        let manifest: crate::manifest::Manifest = serde_saphyr::from_str(yaml).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, std::path::Path::new(env!("CARGO_MANIFEST_DIR")), "study", &mut builder)?;
        Ok(builder)
    }

    #[test]
    fn the_experiment_plans_one_stage_with_resolved_illuminants() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/spectral_resolution.yaml")).unwrap();
        let builder = plan_yaml(&yaml).unwrap();
        let nodes = builder.nodes();
        assert_eq!(nodes.len(), 1);
        assert_eq!((nodes[0].label.as_str(), nodes[0].stage.kind()), ("study/spectral_resolution", "spectral_resolution"));
        let params: StudyParams = serde_json::from_value(nodes[0].stage.params()).unwrap();
        assert_eq!((params.illuminants.len(), params.bins.len(), params.ranges.len(), params.patches.len()), (2, 6, 2, 24));
    }

    #[test]
    fn bad_sections_point_at_the_manifest() {
        let base = "version: 1\nspectra:\n  A: cie_a_closed_form\nspectral_resolution:\n  chart: ohta\n";
        let e = plan_yaml(&format!("{base}  illuminants: [B]\n  bins: [9]\n  ranges: [[380, 780]]\n")).err().unwrap();
        assert!(format!("{e:#}").contains("illuminant at line 6, column 17: no spectrum named \"B\""), "{e:#}");
        let e = plan_yaml(&format!("{base}  illuminants: [A]\n  bins: [9, 0]\n  ranges: [[380, 780]]\n")).err().unwrap();
        assert!(e.to_string().contains("bins at line 7, column 13: 0 bins"), "{e:#}");
        let e = plan_yaml(&format!("{base}  illuminants: [A]\n  bins: [9]\n  ranges: [[780, 380]]\n")).err().unwrap();
        assert!(format!("{e:#}").contains("range at line 8, column 12") && format!("{e:#}").contains("lo < hi"), "{e:#}");
    }
}
