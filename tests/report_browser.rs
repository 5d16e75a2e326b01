//! The report as a reader sees it, in a real browser (issue 13, item 7): `photomatch run` on
//! a small real study (the Cornell box at 16×16 pixels compared with another seed's render,
//! found through `summary.json`'s outputs), then headless Chromium opens a copy of the
//! report with a checking script added, at 1280 px wide, and the test reads back what the
//! script found: every `<img>` decoded with a size, every `<svg>` laid out with a size, and
//! nothing wider than the window. A screenshot is left beside the report for a person to
//! look at. Without Chromium (`/usr/bin/chromium` or `chromium` on `PATH`; Debian's
//! `chromium` package, which `.ci/run` installs) the test says it skipped and passes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The width the report must fit.
const WIDTH: u32 = 1280;

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch"))
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .env_remove("PHOTOMATCH_CACHE")
        .args(args)
        .output()
        .unwrap()
}

/// experiments/cornell_box.yaml at 16×16 and 16 spp, its data paths made absolute, with
/// `more` appended.
fn manifest(more: &str) -> String {
    let text = std::fs::read_to_string(format!("{ROOT}/experiments/cornell_box.yaml")).unwrap();
    let replaced = text
        .replace("../data/", &format!("{ROOT}/data/"))
        .replace("resolution: [256, 256]", "resolution: [16, 16]")
        .replace("spp: 256", "spp: 16");
    assert!(
        replaced.contains("resolution: [16, 16]") && replaced.contains("spp: 16"),
        "cornell_box.yaml changed its render section"
    );
    format!("{replaced}{more}")
}

/// Chromium, where it is installed.
fn chromium() -> Option<PathBuf> {
    let on_path = std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|d| d.join("chromium"));
    std::iter::once(PathBuf::from("/usr/bin/chromium")).chain(on_path).find(|p| p.is_file())
}

/// Runs after the page and its images have loaded; writes what it found into the DOM as
/// JSON, for `--dump-dom` to hand back.
const CHECK: &str = r#"<script>
window.addEventListener('load', () => {
  const what = e => e.getAttribute('alt') || e.closest('figure')?.querySelector('figcaption')?.textContent || e.outerHTML.slice(0, 60);
  const broken = [...document.images].filter(i => !(i.complete && i.naturalWidth > 0)).map(what);
  const unsized = [...document.querySelectorAll('svg')].filter(s => { const r = s.getBoundingClientRect(); return !(r.width > 0 && r.height > 0); }).map(what);
  // What sticks out past the window and is not inside a box that scrolls it.
  const wide = [...document.body.querySelectorAll('*')].filter(e => e.getBoundingClientRect().right > innerWidth + 0.5 && !e.closest('.scroll')).map(e => e.tagName + ' ' + e.textContent.slice(0, 40));
  const out = document.createElement('pre');
  out.id = 'photomatch-check';
  out.textContent = JSON.stringify({ scroll_width: document.documentElement.scrollWidth, inner_width: innerWidth, images: document.images.length, svgs: document.querySelectorAll('svg').length, broken, unsized, wide });
  document.body.appendChild(out);
});
</script>"#;

/// Chromium's headless flags: no network, no profile of its own, nothing in the background.
fn headless(browser: &Path, profile: &Path) -> Command {
    let mut c = Command::new(browser);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .arg(format!("--window-size={WIDTH},2000"))
    // Waits for the page's tasks (image decoding, the load event) before dumping.
    .arg("--virtual-time-budget=10000");
    c
}

#[test]
fn the_report_fits_1280_pixels_and_every_image_loads_in_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("photo_source.yaml"), manifest("")).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache", "--reports", "reports", "photo_source.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // summary.json names the render's EXR in the cache: no need to know the cache's layout.
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("reports/photo_source/summary.json")).unwrap()).unwrap();
    let render = summary["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "render").unwrap();
    let exr = d.join("cache").join(render["outputs"]["render.exr"].as_str().unwrap());
    std::fs::copy(exr, d.join("photo.exr")).unwrap();

    let compare = "compare:\n  photo: photo.exr\n  regions:\n    - {name: left wall, rect: [2, 2, 10, 14]}\n";
    std::fs::write(d.join("matched.yaml"), manifest(compare).replace("seed: 0", "seed: 1")).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache", "--reports", "reports", "--json", "matched.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let compare_stage = run["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "compare").unwrap();
    assert!(
        Path::new(compare_stage["outputs"]["comparison.json"].as_str().unwrap()).is_file(),
        "run --json names each output: {compare_stage}"
    );
    let report = d.join("reports/matched/report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("reports/matched/summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["metrics"]["beyond_noise"], false,
        "another seed of the same render is within noise: {}",
        summary["metrics"]
    );
    assert!(summary["metrics"]["relative_mse"].as_f64().is_some_and(|m| m >= 0.0), "{}", summary["metrics"]);

    let Some(browser) = chromium() else {
        eprintln!("skipped: no Chromium (install Debian's `chromium` package to check the report in a browser)");
        return;
    };
    let checked = d.join("checked.html");
    std::fs::write(&checked, html.replacen("</body>", &format!("{CHECK}\n</body>"), 1)).unwrap();
    let url = format!("file://{}", checked.display());
    let dom = headless(&browser, &d.join("profile")).arg("--dump-dom").arg(&url).output().unwrap();
    assert!(dom.status.success(), "chromium failed: {}", String::from_utf8_lossy(&dom.stderr));
    let dom = String::from_utf8_lossy(&dom.stdout);
    let start = dom.find("<pre id=\"photomatch-check\">").expect("the checking script ran") + "<pre id=\"photomatch-check\">".len();
    let found: serde_json::Value = serde_json::from_str(
        &dom[start..start + dom[start..].find("</pre>").unwrap()]
            .replace("&amp;", "&")
            .replace("&lt;", "<")
            .replace("&gt;", ">"),
    )
    .unwrap();
    eprintln!("chromium at {WIDTH} px: {found}");
    assert_eq!(found["inner_width"], WIDTH);
    assert!(
        found["scroll_width"].as_u64().unwrap() <= u64::from(WIDTH),
        "the page is wider than the window: {found}"
    );
    assert!(
        found["images"].as_u64().unwrap() >= 2 && found["svgs"].as_u64().unwrap() >= 2,
        "the render's and the comparison's figures are on the page: {found}"
    );
    assert_eq!(
        (&found["broken"], &found["unsized"], &found["wide"]),
        (&serde_json::json!([]), &serde_json::json!([]), &serde_json::json!([])),
        "{found}"
    );

    // A screenshot for a person to look at (kept only with PHOTOMATCH_KEEP_SCREENSHOT=DIR).
    let png = d.join("report.png");
    let shot = headless(&browser, &d.join("profile"))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", report.display()))
        .output()
        .unwrap();
    assert!(
        shot.status.success() && std::fs::read(&png).unwrap().starts_with(b"\x89PNG"),
        "no screenshot: {}",
        String::from_utf8_lossy(&shot.stderr)
    );
    if let Some(keep) = std::env::var_os("PHOTOMATCH_KEEP_SCREENSHOT") {
        std::fs::copy(&png, Path::new(&keep).join("report.png")).unwrap();
        std::fs::copy(&report, Path::new(&keep).join("report.html")).unwrap();
    }
}
