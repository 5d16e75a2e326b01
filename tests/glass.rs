//! End-to-end test of glass through the `photomatch` binary: a dispersive BK7 ball and a
//! plain n = 1.5 one, inside a glowing enclosure with a point light, render with hero
//! wavelengths and with box bins, exit 0 with no invalid sample, and the log says the scene
//! has dispersive glass; `photomatch brdf` reports R + T = 1 and no χ² for it.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_photomatch");

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Two glass balls in a dim two-sided emitting sphere with a point light, 16 × 16 pixels.
fn glass_manifest(spectral: &str) -> String {
    let camera = concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras/rawtoaces_nikon_d810.csv");
    format!(
        "version: 1
spectra:
  lamp: {{blackbody: {{kelvin: 3000}}}}
camera: {{csv: {{file: {camera}}}}}
scene:
  units: metres
  materials:
    grey: {{lambertian: {{reflectance: 0.5}}}}
    bk7: {{glass: {{ior: {{sellmeier: bk7}}}}}}
    window: {{glass: {{ior: 1.5}}}}
  objects:
    - name: room
      shape: {{sphere: {{center: [0, 0, 0], radius: 10}}}}
      material: grey
      emission: {{spectrum: lamp, scale: 1e-3, two_sided: true}}
    - name: ball
      shape: {{sphere: {{center: [-0.6, 0, 0], radius: 0.5}}}}
      material: bk7
    - name: pane ball
      shape: {{sphere: {{center: [0.6, 0, 0], radius: 0.5}}}}
      material: window
  point_lights:
    - {{position: [0, 3, -2], intensity: {{spectrum: lamp, scale: 1}}}}
  view: {{position: [0, 0, -5], look_at: [0, 0, 0], up: [0, 1, 0], fov_deg: 30}}
render:
  resolution: [16, 16]
  spp: 8
  max_depth: 12
  spectral: {spectral}
"
    )
}

/// Hero wavelengths and box bins both render the glass: exit 0, "invalid samples 0" in
/// the summary, a finite positive luminance, and (with -v) one log line naming the
/// dispersive glass; the record and the log list the material models in use.
#[test]
fn a_glass_ball_renders_with_hero_wavelengths_and_with_bins() {
    for spectral in ["{hero: visible}", "{bins: {count: 8, lo_nm: 400, hi_nm: 700}}"] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("glass.yaml"), glass_manifest(spectral)).unwrap();
        let cache = dir.path().join("cache");
        let out = photomatch(dir.path(), &["--cache", cache.to_str().unwrap(), "-v", "run", "--json", "glass.yaml"]);
        let stderr = text(&out.stderr);
        assert!(out.status.success(), "{spectral}: {stderr}");
        assert_eq!(stderr.matches("dispersive glass (n =").count(), 1, "{spectral}: {stderr}");
        assert!(stderr.contains("material \"bk7\""), "{stderr}");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reports/glass/summary.json")).unwrap()).unwrap();
        let render = summary["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "render").unwrap();
        let metric = |name: &str| render["metrics"].as_array().unwrap().iter().find(|m| m[0] == name).map(|m| m[1].clone());
        assert_eq!(metric("invalid_samples"), Some("0".into()), "{spectral}: {render}");
        let models = metric("material_models").unwrap();
        assert!(models.as_str().unwrap().contains("1 dispersive glass") && stderr.contains("scene analysis: materials"), "{spectral}: {models}");
        let luminance: f64 = metric("mean_luminance_cd_m2").unwrap().as_str().unwrap().parse().unwrap();
        assert!(luminance.is_finite() && luminance > 0.0, "{spectral}: {render}");
    }
}

/// `photomatch brdf` on glass: the albedo is R + T = 1 at every angle (energy, without the
/// radiance's 1/η²), the reflected and refracted directions are reciprocal, and there is
/// no χ² p-value, with the reason; for BK7 too, one bin per sample.
#[test]
fn brdf_reports_glass_as_lossless_with_no_density() {
    let dir = tempfile::tempdir().unwrap();
    for yaml in ["{glass: {ior: 1.5}}", "{glass: {ior: {sellmeier: bk7}}}"] {
        let out = photomatch(dir.path(), &["brdf", "--material", yaml, "--samples", "1024", "--json"]);
        assert!(out.status.success(), "{yaml}: {}", text(&out.stderr));
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for a in r["albedo"].as_array().unwrap() {
            assert!((a["albedo"].as_f64().unwrap() - 1.0).abs() < 1e-12, "{yaml}: {a}");
        }
        assert!(r["chi2_p_value"].is_null() && r["chi2_test"].as_str().unwrap().contains("delta"), "{r}");
        assert!(r["reciprocity_max_rel_error"].as_f64().unwrap() < 1e-9, "{r}");
        assert_eq!(r["invalid_fraction"].as_f64(), Some(0.0));
    }
    let out = photomatch(dir.path(), &["brdf", "--material", "{glass: {ior: 0.5}}"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--material:1:15") && text(&out.stderr).contains("at least 1"), "{}", text(&out.stderr));
}
