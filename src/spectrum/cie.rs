//! The tables the binary carries (embedded from `data/` with `include_str!`, so it stands
//! alone): CIE colour-matching functions, CIE and ISO illuminants, and the ColorChecker
//! Classic reflectance sets with their patch names. Provenance: `data/SOURCES.md`.

use std::sync::OnceLock;

use super::csv::CsvTable;
use super::{Outside, Spectrum};

/// A CIE standard observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Observer {
    /// CIE 1931 2° (fields up to 4°).
    #[serde(rename = "cie1931_2deg")]
    Cie1931TwoDegree,
    /// CIE 1964 10° (larger fields).
    #[serde(rename = "cie1964_10deg")]
    Cie1964TenDegree,
}

/// The three colour-matching functions x̄, ȳ, z̄ of an observer (1 nm, 360–830 nm, zero outside).
#[derive(Clone, Debug, PartialEq)]
pub struct Cmf {
    /// x̄(λ), ȳ(λ), z̄(λ).
    pub xyz: [Spectrum; 3],
}

impl Cmf {
    /// The tabulated range, 360–830 nm.
    pub fn range(&self) -> (f64, f64) {
        self.xyz[1].range()
    }
}

/// Parses an embedded table; they are checked by this module's tests, so failing is a bug.
fn embedded(label: &str, text: &str) -> CsvTable {
    CsvTable::parse(text, label).unwrap_or_else(|e| panic!("embedded table is invalid: {e}"))
}

impl Observer {
    /// The observer's colour-matching functions.
    pub fn cmf(self) -> &'static Cmf {
        static CMF: [OnceLock<Cmf>; 2] = [OnceLock::new(), OnceLock::new()];
        let (slot, label, text, cols) = match self {
            Observer::Cie1931TwoDegree => (&CMF[0], "data/cmf/cie1931_2deg_xyz_1nm.csv", include_str!("../../data/cmf/cie1931_2deg_xyz_1nm.csv"), ["x_bar", "y_bar", "z_bar"]),
            Observer::Cie1964TenDegree => (&CMF[1], "data/cmf/cie1964_10deg_xyz_1nm.csv", include_str!("../../data/cmf/cie1964_10deg_xyz_1nm.csv"), ["x_bar_10", "y_bar_10", "z_bar_10"]),
        };
        slot.get_or_init(|| {
            let t = embedded(label, text);
            Cmf { xyz: cols.map(|c| t.spectrum(c, Outside::Zero).unwrap_or_else(|e| panic!("{e}"))) }
        })
    }
}

/// The embedded illuminant tables (relative spectral power, zero outside their range).
const ILLUMINANT_FILES: [(&str, &str); 6] = [
    ("data/illuminants/cie_illuminant_a_5nm.csv", include_str!("../../data/illuminants/cie_illuminant_a_5nm.csv")),
    ("data/illuminants/cie_d_series_5nm.csv", include_str!("../../data/illuminants/cie_d_series_5nm.csv")),
    ("data/illuminants/cie_fl_series_5nm.csv", include_str!("../../data/illuminants/cie_fl_series_5nm.csv")),
    ("data/illuminants/cie_led_series_5nm.csv", include_str!("../../data/illuminants/cie_led_series_5nm.csv")),
    ("data/illuminants/cie_hp_series_5nm.csv", include_str!("../../data/illuminants/cie_hp_series_5nm.csv")),
    ("data/illuminants/iso7589_studio_tungsten_5nm.csv", include_str!("../../data/illuminants/iso7589_studio_tungsten_5nm.csv")),
];

fn illuminant_tables() -> &'static [CsvTable] {
    static TABLES: OnceLock<Vec<CsvTable>> = OnceLock::new();
    TABLES.get_or_init(|| ILLUMINANT_FILES.iter().map(|(label, text)| embedded(label, text)).collect())
}

/// The names [`illuminant`] knows: `A`, `D50`, `D55`, `D65`, `D75`, `FL1`–`FL12`,
/// `FL3_1`–`FL3_15`, `LED_B1`…`LED_V2`, `HP1`–`HP5`, `iso7589_studio_tungsten`.
pub fn illuminant_names() -> Vec<&'static str> {
    illuminant_tables().iter().flat_map(|t| t.column_names()).collect()
}

/// A CIE (or ISO 7589) illuminant by name, from its table (relative, zero outside the table;
/// note that the A and D tables here stop at 780 nm). `None` for an unknown name. For A's
/// closed form over any range use [`super::blackbody::cie_a`].
pub fn illuminant(name: &str) -> Option<Spectrum> {
    let table = illuminant_tables().iter().find(|t| t.column_names().any(|c| c == name))?;
    table.spectrum(name, Outside::Zero).ok()
}

/// A ColorChecker Classic reflectance set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChartSet {
    /// BabelColor average of 30 charts, 380–730 nm every 10 nm (held flat beyond 730).
    Babelcolor,
    /// N. Ohta (1997), 380–780 nm every 5 nm (the ISO 17321-1 table).
    Ohta,
}

/// One ColorChecker patch.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// 1-based position, left to right, top to bottom (1 = dark skin, 24 = black 2).
    pub index: usize,
    /// The column name in the CSV (`dark_skin`).
    pub column: String,
    /// The original name (`dark skin`).
    pub name: String,
    /// Reflectance factor, held at the end values outside the table.
    pub reflectance: Spectrum,
}

/// `(index, column, name)` of the 24 patches, from `data/colorchecker/patch_names.csv`.
fn patch_names() -> Vec<(usize, String, String)> {
    include_str!("../../data/colorchecker/patch_names.csv")
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.splitn(5, ',').collect();
            (f[0].parse().expect("patch index is a number"), f[3].to_string(), f[4].trim_matches('"').to_string())
        })
        .collect()
}

impl ChartSet {
    /// The 24 patches in chart order.
    pub fn patches(self) -> &'static [Patch] {
        static SETS: [OnceLock<Vec<Patch>>; 2] = [OnceLock::new(), OnceLock::new()];
        let (slot, label, text) = match self {
            ChartSet::Babelcolor => (&SETS[0], "data/colorchecker/colorchecker_classic_babelcolor_avg_10nm.csv", include_str!("../../data/colorchecker/colorchecker_classic_babelcolor_avg_10nm.csv")),
            ChartSet::Ohta => (&SETS[1], "data/colorchecker/colorchecker_classic_ohta_5nm.csv", include_str!("../../data/colorchecker/colorchecker_classic_ohta_5nm.csv")),
        };
        slot.get_or_init(|| {
            let t = embedded(label, text);
            patch_names()
                .into_iter()
                .map(|(index, column, name)| {
                    let reflectance = t.reflectance(&column).unwrap_or_else(|e| panic!("{e}")).spectrum;
                    Patch { index, column, name, reflectance }
                })
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::integrate::integrate;

    #[test]
    fn y_bar_integrates_to_the_cie_constant() {
        let cmf = Observer::Cie1931TwoDegree.cmf();
        assert_eq!(cmf.range(), (360.0, 830.0));
        let y = integrate(&cmf.xyz[1], 360.0, 830.0);
        assert!((y - 106.857).abs() < 5e-4, "{y}");
        // pbrt-v4 checks ∫x̄ and ∫z̄ against the same constant within 0.5 %.
        for s in [&cmf.xyz[0], &cmf.xyz[2]] {
            assert!((integrate(s, 360.0, 830.0) / 106.856895 - 1.0).abs() < 5e-3);
        }
        let y10 = Observer::Cie1964TenDegree.cmf();
        assert_eq!(y10.range(), (360.0, 830.0));
    }

    #[test]
    fn every_embedded_illuminant_loads() {
        let names = illuminant_names();
        assert_eq!(names.len(), 1 + 4 + 27 + 9 + 5 + 1);
        for n in &names {
            let s = illuminant(n).unwrap();
            assert!(s.max_value() > 0.0, "{n}");
        }
        assert!(illuminant("D66").is_none());
        assert!((illuminant("D65").unwrap().eval(560.0) - 100.0).abs() < 0.5);
    }

    #[test]
    fn both_charts_have_24_named_patches() {
        for set in [ChartSet::Babelcolor, ChartSet::Ohta] {
            let p = set.patches();
            assert_eq!(p.len(), 24);
            assert_eq!((p[0].index, p[0].column.as_str(), p[0].name.as_str()), (1, "dark_skin", "dark skin"));
            assert_eq!(p[18].name, "white 9.5 (.05 D)");
            assert_eq!(p[23].column, "black_2");
            assert_eq!(p[5].reflectance.outside(), Outside::Hold);
        }
        assert_eq!(ChartSet::Babelcolor.patches()[0].reflectance.range(), (380.0, 730.0));
    }
}
