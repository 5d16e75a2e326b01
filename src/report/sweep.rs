//! The sweep table: one row per sweep point, its swept values and then every metric of the
//! stages that point has of its own (`role.metric`), so it is points × metrics however the
//! sweep grows. The report writes it whole to `sweep.csv` and `summary.json`; the page shows
//! it whole up to [`FULL_ROWS`] rows, and past that a [`Summary`]: the first and last rows,
//! the rows with the lowest and highest value of each numeric metric, which together stay a
//! few hundred kilobytes however many points the sweep has. Whole or summarised, the page
//! plots each numeric metric against the swept value ([`SweepTable::plots`]), on a log axis
//! when the sweep is log-spaced.

use std::fmt::Write as _;

use serde::Serialize;

use crate::fit::Spacing;
use crate::plot::{Axis, Colour, Mark, Plot, Series};

/// The most rows the page shows whole; a longer table is summarised.
pub const FULL_ROWS: usize = 300;
/// Rows shown from each end of a summarised table.
const END_ROWS: usize = 5;
/// Numeric metrics plotted; the rest are in `sweep.csv`.
pub const MAX_PLOTS: usize = 12;

/// The sweep, aggregated into one table.
#[derive(Debug, Clone, Serialize)]
pub struct SweepTable {
    /// Column names: the swept paths, then `role.metric` for every metric of the stages a
    /// sweep point has of its own (stages every point shares are in the stage metrics).
    pub columns: Vec<String>,
    /// How many of the first columns are swept paths.
    pub swept: usize,
    /// One row per sweep point; cells as text (empty where a variant lacks a metric).
    pub rows: Vec<Vec<String>>,
}

/// What the page shows of a table longer than [`FULL_ROWS`].
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The rows shown, in table order.
    pub rows: Vec<ShownRow>,
    /// One plot (SVG markup) per numeric metric, at most [`MAX_PLOTS`].
    pub plots: Vec<String>,
    /// Numeric metrics not plotted because there were more than [`MAX_PLOTS`].
    pub unplotted: usize,
}

/// A row of a summarised table.
#[derive(Debug, Clone, Serialize)]
pub struct ShownRow {
    /// Its 1-based number in the whole table (and line of `sweep.csv` after the header).
    pub number: usize,
    /// Why it is shown: `first`, `last`, `lowest render.error`, ….
    pub why: String,
    /// Its cells.
    pub cells: Vec<String>,
}

impl SweepTable {
    /// The numbers of the rows a summary shows (0-based, ascending) with why each is shown,
    /// or `None` when the table is short enough to show whole.
    pub fn shown_rows(&self) -> Option<Vec<(usize, Vec<String>)>> {
        let n = self.rows.len();
        if n <= FULL_ROWS {
            return None;
        }
        let mut why: Vec<Vec<String>> = vec![Vec::new(); n];
        for i in 0..END_ROWS {
            why[i].push("first".into());
            why[n - 1 - i].push("last".into());
        }
        for (c, values) in self.numeric_metrics() {
            let finite = || values.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v)));
            // The first row wins a tie, so the choice is the same on every run.
            let lowest = finite().fold(None, |best: Option<(usize, f64)>, (i, v)| if best.is_some_and(|(_, b)| b <= v) { best } else { Some((i, v)) });
            let highest = finite().fold(None, |best: Option<(usize, f64)>, (i, v)| if best.is_some_and(|(_, b)| b >= v) { best } else { Some((i, v)) });
            for (extreme, at) in [("lowest", lowest), ("highest", highest)] {
                if let Some((i, _)) = at {
                    why[i].push(format!("{extreme} {}", self.columns[c]));
                }
            }
        }
        Some(why.into_iter().enumerate().filter(|(_, w)| !w.is_empty()).collect())
    }

    /// The summary the page shows in place of a table longer than [`FULL_ROWS`].
    pub fn summary(&self) -> anyhow::Result<Option<Summary>> {
        let Some(shown) = self.shown_rows() else { return Ok(None) };
        let rows = shown.into_iter().map(|(i, why)| ShownRow { number: i + 1, why: why.join(", "), cells: self.rows[i].clone() }).collect();
        let (plots, unplotted) = self.plots()?;
        Ok(Some(Summary { rows, plots, unplotted }))
    }

    /// One plot (SVG markup) of each numeric metric against the swept value, at most
    /// [`MAX_PLOTS`], and how many numeric metrics were not plotted. The horizontal axis
    /// is logarithmic when the swept values are log-spaced ([`Spacing::of`]).
    pub fn plots(&self) -> anyhow::Result<(Vec<String>, usize)> {
        let metrics = self.numeric_metrics();
        let (x_label, xs) = self.x_axis();
        let log = self.swept > 0 && Spacing::of(&xs) == Spacing::Log;
        // A line through one swept value in order; dots when several values vary at once,
        // since neighbours along one of them are then not neighbours in the sweep.
        let mark = if self.swept == 1 { Mark::Line } else { Mark::Dots };
        let mut plots = Vec::new();
        for (c, values) in metrics.iter().take(MAX_PLOTS) {
            let mut points: Vec<(f64, f64)> = xs.iter().zip(values).filter_map(|(&x, &y)| Some((x, y?))).collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = &self.columns[*c];
            let x = if log { Axis::log(&x_label, None) } else { Axis::linear(&x_label, None) };
            let mut plot = Plot::new(&format!("{name} over the sweep"), x, Axis::linear(name, None));
            plot.series.push(Series { name: name.clone(), colour: Colour::nth(0), mark, points });
            plots.push(plot.to_svg()?);
        }
        Ok((plots, metrics.len().saturating_sub(MAX_PLOTS)))
    }

    /// The whole table as CSV (RFC 4180: a header line, then one line per row).
    pub fn to_csv(&self) -> String {
        let mut csv = String::new();
        for line in std::iter::once(&self.columns).chain(&self.rows) {
            let cells: Vec<String> = line.iter().map(|c| csv_field(c)).collect();
            let _ = writeln!(csv, "{}", cells.join(","));
        }
        csv
    }

    /// Every metric column whose cells are all numbers (or empty) and not all the same
    /// number (one value has no lowest and highest row, and its plot is a flat line), with
    /// its values.
    fn numeric_metrics(&self) -> Vec<(usize, Vec<Option<f64>>)> {
        let varies = |v: &[Option<f64>]| {
            let mut values = v.iter().flatten();
            values.next().is_some_and(|first| values.any(|x| x != first))
        };
        (self.swept..self.columns.len()).filter_map(|c| self.numeric(c).map(|v| (c, v))).filter(|(_, v)| varies(v)).collect()
    }

    /// Column `c` as numbers, or `None` if some cell is neither a number nor empty (a
    /// metric recorded as `null` counts as empty; ±∞ and NaN are not drawable, so empty too).
    fn numeric(&self, c: usize) -> Option<Vec<Option<f64>>> {
        self.rows
            .iter()
            .map(|row| match row[c].as_str() {
                "" | "null" => Some(None),
                cell => cell.parse::<f64>().ok().map(|v| v.is_finite().then_some(v)),
            })
            .collect()
    }

    /// The plots' horizontal axis: the first swept path whose values are all numbers, else
    /// the sweep point's number.
    fn x_axis(&self) -> (String, Vec<f64>) {
        let numeric = (0..self.swept).find_map(|c| self.numeric(c).and_then(|v| v.into_iter().collect::<Option<Vec<f64>>>()).map(|v| (c, v)));
        match numeric {
            Some((c, xs)) => (self.columns[c].clone(), xs),
            None => ("sweep point".into(), (1..=self.rows.len()).map(|i| i as f64).collect()),
        }
    }
}

/// A CSV field: quoted (with quotes doubled) when it holds a comma, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` rows of `x` and metrics `m.square` (numeric) and `m.note` (text).
    fn table(n: usize) -> SweepTable {
        let rows = (0..n).map(|i| vec![i.to_string(), ((i as f64 - 400.0).powi(2)).to_string(), format!("note, \"{i}\"")]).collect();
        SweepTable { columns: vec!["x".into(), "m.square".into(), "m.note".into()], swept: 1, rows }
    }

    #[test]
    fn a_short_table_is_shown_whole_and_a_long_one_summarised() {
        assert!(table(FULL_ROWS).shown_rows().is_none());
        let t = table(1000);
        let shown = t.shown_rows().unwrap();
        let numbers: Vec<usize> = shown.iter().map(|(i, _)| *i).collect();
        assert_eq!(numbers, [0, 1, 2, 3, 4, 400, 995, 996, 997, 998, 999]);
        assert_eq!(shown[0].1, ["first"]);
        assert_eq!(shown[5].1, ["lowest m.square"]);
        assert_eq!(shown[10].1, ["last", "highest m.square"], "the text column has no extremes");
        let summary = t.summary().unwrap().unwrap();
        assert_eq!((summary.rows.len(), summary.rows[5].number, summary.rows[5].why.as_str()), (11, 401, "lowest m.square"));
        assert_eq!((summary.plots.len(), summary.unplotted), (1, 0));
        assert!(summary.plots[0].starts_with("<svg") && summary.plots[0].contains("m.square over the sweep"));
    }

    #[test]
    fn csv_holds_every_row_with_fields_quoted_where_needed() {
        let csv = table(3).to_csv();
        assert_eq!(csv, "x,m.square,m.note\n0,160000,\"note, \"\"0\"\"\"\n1,159201,\"note, \"\"1\"\"\"\n2,158404,\"note, \"\"2\"\"\"\n");
    }

    #[test]
    fn empty_null_and_infinite_cells_do_not_make_a_column_textual() {
        let mut t = table(FULL_ROWS + 1);
        t.rows[0][1] = String::new();
        t.rows[1][1] = "null".into();
        t.rows[2][1] = "inf".into();
        assert_eq!(t.numeric_metrics().len(), 1);
        let mut constant = t.clone();
        constant.rows.iter_mut().for_each(|r| r[1] = "2".into());
        assert!(constant.numeric_metrics().is_empty(), "a constant column has no extremes to show");
        t.rows[3][1] = "n/a".into();
        assert!(t.numeric_metrics().is_empty());
    }
}
