//! The `spectra:` section: named spectra that other sections refer to by name.
//!
//! ```yaml
//! spectra:
//!   lamp:     {csv: {file: ../data/illuminants/cie_illuminant_a_5nm.csv, column: A, outside: zero}}
//!   red:      {csv: {file: chart.csv, column: red, outside: hold, reflectance: true}}
//!   filter:   {inline: {points: [[400, 0.1], [550, 0.8], [700, 0.2]], outside: zero}}
//!   tungsten: {blackbody: {kelvin: 3200}}
//!   d65:      {cie: D65}
//!   a:        cie_a_closed_form
//! ```
//!
//! Every entry states its rule outside the tabulated range (`zero` or `hold`), or has one
//! fixed by its kind (CIE tables and analytic spectra: zero outside their 300–830 nm table).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use crate::spectrum::blackbody::{blackbody_spectrum, cie_a_spectrum};
use crate::spectrum::csv::CsvTable;
use crate::spectrum::{cie, Outside, Spectrum};

/// One named spectrum: a map with a single key saying where it comes from.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SpectrumSpec {
    /// A column of a `wavelength_nm,...` CSV file.
    Csv(CsvSpec),
    /// Wavelength/value pairs written in the manifest.
    Inline(InlineSpec),
    /// Planck's law, spectral radiance in W m⁻² sr⁻¹ nm⁻¹, tabulated every 1 nm over 300–830 nm.
    Blackbody(BlackbodySpec),
    /// An embedded CIE (or ISO 7589) illuminant table by name: `A`, `D65`, `FL2`, `LED_B3`, ...
    Cie(Spanned<String>),
    /// CIE illuminant A by its closed-form definition (c₂ = 1.435e-2 m K, 2848 K), relative
    /// (100 at 560 nm), tabulated every 1 nm over 300–830 nm.
    CieAClosedForm,
}

/// `csv:` — a column of a CSV file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CsvSpec {
    /// The file, relative to the manifest's directory.
    pub file: Spanned<PathBuf>,
    /// The column's name in the header.
    pub column: Spanned<String>,
    /// The value outside the table: `zero` or `hold`.
    pub outside: Outside,
    /// Check the column as a reflectance factor: negative values are errors, values above 1
    /// warnings.
    #[serde(default)]
    pub reflectance: bool,
}

/// `inline:` — pairs `[wavelength_nm, value]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InlineSpec {
    /// `[[nm, value], ...]`, strictly increasing in nm.
    pub points: Spanned<Vec<Spanned<[f64; 2]>>>,
    /// The value outside the table: `zero` or `hold`.
    pub outside: Outside,
}

/// `blackbody:` — Planck's law at a temperature.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BlackbodySpec {
    /// The temperature in kelvin (positive).
    pub kelvin: Spanned<f64>,
}

/// `line L, column C` of a spanned manifest value.
fn at<T>(s: &Spanned<T>) -> String {
    format!("line {}, column {}", s.referenced.line(), s.referenced.column())
}

impl SpectrumSpec {
    /// Loads the spectrum this entry describes (paths relative to `dir`). Errors name the CSV
    /// file and line, or the manifest line and column of the offending value.
    pub fn resolve(&self, dir: &Path) -> anyhow::Result<Spectrum> {
        match self {
            SpectrumSpec::Csv(c) => {
                let path = dir.join(&c.file.value);
                let table = CsvTable::read(&path).with_context(|| format!("spectra: csv file at manifest {} (paths are relative to the manifest's directory)", at(&c.file)))?;
                let spectrum = if c.reflectance {
                    table.reflectance(&c.column.value)?.spectrum.with_outside(c.outside)
                } else {
                    table.spectrum(&c.column.value, c.outside)?
                };
                Ok(spectrum)
            }
            SpectrumSpec::Inline(i) => {
                let points = &i.points.value;
                if points.len() < 2 {
                    anyhow::bail!("spectra: inline points at manifest {}: {} point(s); a spectrum needs two at least", at(&i.points), points.len());
                }
                for (k, p) in points.iter().enumerate() {
                    let [w, v] = p.value;
                    let bad = if !(w.is_finite() && v.is_finite()) {
                        Some("is not a finite number".to_string())
                    } else if w <= 0.0 {
                        Some(format!("has wavelength {w} nm, which is not positive"))
                    } else if k > 0 && w <= points[k - 1].value[0] {
                        Some(format!("has wavelength {w} nm, not above the previous point's {} nm; wavelengths must strictly increase", points[k - 1].value[0]))
                    } else {
                        None
                    };
                    if let Some(why) = bad {
                        anyhow::bail!("spectra: inline point {} at manifest {} {why}", k + 1, at(p));
                    }
                }
                let (w, v): (Vec<f64>, Vec<f64>) = points.iter().map(|p| (p.value[0], p.value[1])).unzip();
                Ok(Spectrum::new(w, v, i.outside)?)
            }
            SpectrumSpec::Blackbody(b) => {
                let t = b.kelvin.value;
                if !(t.is_finite() && t > 0.0) {
                    anyhow::bail!("spectra: blackbody kelvin {t} at manifest {} must be a positive temperature in kelvin", at(&b.kelvin));
                }
                Ok(blackbody_spectrum(t))
            }
            SpectrumSpec::Cie(name) => cie::illuminant(&name.value).ok_or_else(|| {
                anyhow::anyhow!("spectra: no CIE illuminant {:?} (manifest {}); known: {}", name.value, at(name), cie::illuminant_names().join(", "))
            }),
            SpectrumSpec::CieAClosedForm => Ok(cie_a_spectrum()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn resolve(yaml: &str, dir: &Path) -> anyhow::Result<Spectrum> {
        let map: BTreeMap<String, SpectrumSpec> = serde_saphyr::from_str(yaml).map_err(|e| anyhow::anyhow!("{e}"))?;
        map.values().next().unwrap().resolve(dir)
    }

    fn data_dir() -> &'static Path {
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data"))
    }

    #[test]
    fn every_kind_resolves() {
        let a = resolve("a: {csv: {file: illuminants/cie_illuminant_a_5nm.csv, column: A, outside: zero}}", data_dir()).unwrap();
        assert_eq!((a.range(), a.outside()), ((300.0, 780.0), Outside::Zero));
        let r = resolve("r: {csv: {file: colorchecker/colorchecker_classic_ohta_5nm.csv, column: red, outside: hold, reflectance: true}}", data_dir()).unwrap();
        assert_eq!(r.outside(), Outside::Hold);
        let i = resolve("f: {inline: {points: [[400, 0.1], [550, 0.8], [700, 0.2]], outside: zero}}", data_dir()).unwrap();
        assert!((i.eval(475.0) - 0.45).abs() < 1e-12);
        let b = resolve("t: {blackbody: {kelvin: 6000}}", data_dir()).unwrap();
        assert!((b.eval(600.0) * 1e9 / 2.86772e13 - 1.0).abs() < 1e-3);
        let d = resolve("d: {cie: D65}", data_dir()).unwrap();
        assert_eq!(d.eval(560.0), cie::illuminant("D65").unwrap().eval(560.0));
        let c = resolve("a: cie_a_closed_form", data_dir()).unwrap();
        assert!((c.eval(560.0) - 100.0).abs() < 1e-12);
    }

    #[test]
    fn csv_errors_name_file_and_row() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("lamp.csv"), "wavelength_nm,a,r\n400,1,0.5\n500,2,-0.1\n500,3,0.2\n").unwrap();
        let e = resolve("l: {csv: {file: lamp.csv, column: a, outside: zero}}", dir.path()).unwrap_err();
        let msg = format!("{e:#}");
        assert!(msg.contains("lamp.csv:4: wavelength 500 nm repeats 500 nm on line 3"), "{msg}");
        std::fs::write(dir.path().join("lamp.csv"), "wavelength_nm,a,r\n400,1,0.5\n500,2,-0.1\n").unwrap();
        let e = format!("{:#}", resolve("l: {csv: {file: lamp.csv, column: r, outside: hold, reflectance: true}}", dir.path()).unwrap_err());
        assert!(e.contains("lamp.csv:3: column `r`: reflectance -0.1 at 500 nm is negative"), "{e}");
        let e = format!("{:#}", resolve("l: {csv: {file: lamp.csv, column: b, outside: zero}}", dir.path()).unwrap_err());
        assert!(e.contains("lamp.csv:1: no column `b`"), "{e}");
        let e = format!("{:#}", resolve("l: {csv: {file: nope.csv, column: b, outside: zero}}", dir.path()).unwrap_err());
        assert!(e.contains("line 1, column 17") && e.contains("nope.csv") && e.contains("cannot read"), "{e}");
    }

    #[test]
    fn inline_and_analytic_errors_point_into_the_manifest() {
        let e = resolve("f:\n  inline:\n    points: [[400, 0.1], [400, 0.8]]\n    outside: zero\n", data_dir()).unwrap_err().to_string();
        assert!(e.contains("inline point 2 at manifest line 3, column 26") && e.contains("strictly increase"), "{e}");
        let e = resolve("f: {inline: {points: [[400, 0.1]], outside: zero}}", data_dir()).unwrap_err().to_string();
        assert!(e.contains("1 point(s)"), "{e}");
        let e = resolve("f: {inline: {points: [[400, .nan], [500, 1]], outside: zero}}", data_dir()).unwrap_err().to_string();
        assert!(e.contains("point 1") && e.contains("not a finite number"), "{e}");
        let e = resolve("t: {blackbody: {kelvin: -5}}", data_dir()).unwrap_err().to_string();
        assert!(e.contains("line 1, column 25") && e.contains("positive temperature"), "{e}");
        let e = resolve("d: {cie: D66}", data_dir()).unwrap_err().to_string();
        assert!(e.contains("no CIE illuminant \"D66\"") && e.contains("D65"), "{e}");
    }

    #[test]
    fn the_outside_rule_must_be_stated() {
        let e = resolve("f: {inline: {points: [[400, 0.1], [500, 0.8]]}}", data_dir()).unwrap_err().to_string();
        assert!(e.contains("outside"), "{e}");
        assert!(resolve("f: {inline: {points: [[400, 0.1], [500, 0.8]], outside: zero, extra: 1}}", data_dir()).is_err());
    }
}
