//! Files embedded in a report: images, plots, HTML fragments and JSON tables, inlined so the
//! report opens from disk with no server and no other file.

use std::path::Path;

use anyhow::Context as _;
use base64::Engine as _;
use serde::Serialize;

/// One embedded file, ready for the template.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// Its caption: what it shows (see [`caption`]).
    pub name: String,
    /// The file's name among its stage's outputs (`report/luminance.svg`), or as the
    /// manifest's `report.include` gives it.
    pub file: String,
    /// The label of the stage that contributed it; `None` for a `report.include` file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stage: Option<String>,
    /// What the template shows.
    pub body: Body,
}

/// A figure's content.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Body {
    /// Inline SVG markup (from a stage or the manifest's `report.include`, trusted).
    Svg {
        /// The markup, with any XML prolog removed.
        markup: String,
    },
    /// A PNG as a `data:` URI.
    Png {
        /// `data:image/png;base64,…`.
        uri: String,
    },
    /// An HTML fragment, inlined as is.
    Html {
        /// The fragment.
        markup: String,
    },
    /// A table from JSON: an array of objects (one row each) or one object (one row per key).
    Table {
        /// Column names.
        columns: Vec<String>,
        /// Cells, as text.
        rows: Vec<Vec<String>>,
    },
    /// Other JSON, pretty-printed.
    Json {
        /// The pretty text.
        text: String,
    },
}

/// File types [`Figure::load`] embeds (by extension).
pub const EXTENSIONS: &[&str] = &["svg", "png", "html", "json"];

/// Largest figure embedded: the report is one file a browser opens from disk, so a figure
/// bigger than this is a mistake (a PNG of the wrong file, a table of a whole cache).
pub const MAX_FIGURE_BYTES: u64 = 256 << 20;

impl Figure {
    /// Reads `path` and embeds it under caption `name`, as the type `file_name`'s extension
    /// says (cached objects have no extension of their own); `None` for a file type that is
    /// not embedded.
    pub fn load(name: &str, file_name: &str, path: &Path) -> anyhow::Result<Option<Figure>> {
        let ext = Path::new(file_name).extension().and_then(|e| e.to_str()).unwrap_or("");
        let read_text = || crate::userfile::read_to_string(path, MAX_FIGURE_BYTES).with_context(|| format!("reading {} for the report", path.display()));
        let body = match ext {
            "svg" => {
                let text = read_text()?;
                let markup = match text.find("<svg") {
                    Some(at) => text[at..].to_string(),
                    None => anyhow::bail!("{} has no <svg> element", path.display()),
                };
                Body::Svg { markup }
            }
            "png" => {
                let bytes = crate::userfile::read(path, MAX_FIGURE_BYTES).with_context(|| format!("reading {} for the report", path.display()))?;
                anyhow::ensure!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG file", path.display());
                Body::Png { uri: format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes)) }
            }
            "html" => Body::Html { markup: read_text()? },
            "json" => {
                let value: serde_json::Value = serde_json::from_str(&read_text()?).with_context(|| format!("{} is not JSON", path.display()))?;
                table(&value).unwrap_or_else(|| Body::Json { text: serde_json::to_string_pretty(&value).expect("a Value serialises") })
            }
            _ => return Ok(None),
        };
        Ok(Some(Figure {
            name: name.to_string(),
            file: file_name.to_string(),
            stage: None,
            body,
        }))
    }
}

/// The caption of a stage's figure `report/NAME.EXT`: the text of its `report/NAME.caption`
/// among `files` (the stage's outputs) when the stage wrote one; else none for an HTML
/// fragment (its tables carry their own captions), and `NAME` made readable
/// (`crop_left_wall` → `Crop left wall`) for the rest.
pub fn caption(file_name: &str, files: &std::collections::BTreeMap<String, std::path::PathBuf>) -> anyhow::Result<String> {
    let stem = Path::new(file_name).with_extension("");
    if let Some(path) = files.get(&format!("{}.caption", stem.display())) {
        return Ok(crate::userfile::read_to_string(path, 1 << 16)
            .with_context(|| format!("reading {} for the report", path.display()))?
            .trim()
            .to_string());
    }
    if file_name.ends_with(".html") {
        return Ok(String::new());
    }
    Ok(stem.file_name().map_or_else(String::new, |n| super::format::readable(&n.to_string_lossy())))
}

/// A JSON value as a table, when it has a table's shape.
fn table(value: &serde_json::Value) -> Option<Body> {
    use serde_json::Value;
    let cell = super::cell_text;
    match value {
        Value::Array(rows) if !rows.is_empty() && rows.iter().all(Value::is_object) => {
            let mut columns: Vec<String> = Vec::new();
            for row in rows {
                for k in row.as_object()?.keys() {
                    if !columns.contains(k) {
                        columns.push(k.clone());
                    }
                }
            }
            let rows = rows.iter().map(|r| columns.iter().map(|c| r.get(c).map(cell).unwrap_or_default()).collect()).collect();
            Some(Body::Table { columns, rows })
        }
        // An empty object would be a table of headers only; it shows as `{}`.
        Value::Object(map) if !map.is_empty() && map.values().all(|v| !v.is_object() && !v.is_array()) => {
            Some(Body::Table { columns: vec!["name".into(), "value".into()], rows: map.iter().map(|(k, v)| vec![k.clone(), cell(v)]).collect() })
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, bytes: &[u8]) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        (dir, p)
    }

    #[test]
    fn json_rows_become_a_table() {
        let (_d, p) = write("t.json", br#"[{"spp": 4, "error": 0.5}, {"spp": 16, "note": "ok"}]"#);
        let f = Figure::load("t", "t.json", &p).unwrap().unwrap();
        assert_eq!(f.body, Body::Table { columns: vec!["error".into(), "spp".into(), "note".into()], rows: vec![vec!["0.5".into(), "4".into(), "".into()], vec!["".into(), "16".into(), "ok".into()]] });
    }

    #[test]
    fn a_real_png_is_inlined_and_a_fake_one_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        image::RgbImage::from_pixel(2, 2, image::Rgb([255, 0, 0])).save(&p).unwrap();
        let Body::Png { uri } = Figure::load("a", "a.png", &p).unwrap().unwrap().body else { panic!("not a PNG body") };
        assert!(uri.starts_with("data:image/png;base64,iVBORw0KGgo"));
        let (_d, fake) = write("b.png", b"GIF89a");
        assert!(Figure::load("b", "b.png", &fake).is_err());
    }

    #[test]
    fn a_caption_file_names_what_a_figure_shows_and_a_readable_name_stands_in() {
        let (_d, p) = write("render.caption", b"The render in sRGB\n");
        let files = [("report/render.caption".to_string(), p)].into();
        assert_eq!(caption("report/render.png", &files).unwrap(), "The render in sRGB");
        assert_eq!(caption("report/crop_left_wall.png", &files).unwrap(), "Crop left wall");
        assert_eq!(caption("report/comparison.html", &files).unwrap(), "", "a fragment captions its own tables");
    }

    #[test]
    fn svg_prolog_is_dropped_and_other_types_skipped() {
        let (_d, p) = write("p.svg", b"<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>");
        assert!(matches!(Figure::load("p", "p.svg", &p).unwrap().unwrap().body, Body::Svg { markup } if markup.starts_with("<svg")));
        let (_d, t) = write("x.txt", b"hi");
        assert_eq!(Figure::load("x", "x.txt", &t).unwrap(), None);
    }
}
