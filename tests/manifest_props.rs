//! Property test: random valid manifests pass validation, and the same manifest written
//! two ways (key order, flow or block style, comments) plans the same stage keys.

use photomatch::cache::StatCache;
use photomatch::dag::PlanBuilder;
use proptest::prelude::*;

/// A random valid manifest's content.
#[derive(Debug, Clone)]
struct Spec {
    description: Option<String>,
    title: Option<String>,
    sweep: Vec<String>,
    zip_titles: bool,
}

fn spec() -> impl Strategy<Value = Spec> {
    let text = "[a-zA-Z0-9 _.,:#'-]{0,24}";
    (proptest::option::of(text), proptest::option::of(text), proptest::collection::vec(text, 0..4), any::<bool>())
        .prop_map(|(description, title, sweep, zip_titles)| Spec { description, title, sweep, zip_titles })
}

fn q(s: &str) -> String {
    serde_json::to_string(s).unwrap()
}

impl Spec {
    /// Block style, in schema order.
    fn block(&self) -> String {
        let mut y = String::from("version: 1\n");
        if let Some(d) = &self.description {
            y += &format!("description: {}\n", q(d));
        }
        y += "report:\n";
        if let Some(t) = &self.title {
            y += &format!("  title: {}\n", q(t));
        }
        y += "  include: []\n";
        if !self.sweep.is_empty() {
            y += "sweep:\n";
            if self.zip_titles {
                y += "  zip: true\n";
            }
            y += "  description:\n";
            for v in &self.sweep {
                y += &format!("    - {}\n", q(v));
            }
            if self.zip_titles {
                y += "  report.title:\n";
                for (i, _) in self.sweep.iter().enumerate() {
                    y += &format!("    - \"t{i}\"\n");
                }
            }
        }
        y
    }

    /// The same content in flow style, sections in reverse order, other quoting, comments.
    fn flow(&self) -> String {
        let mut y = String::from("# generated\n");
        if !self.sweep.is_empty() {
            let list = |v: Vec<String>| v.join(", ");
            // The order of swept keys means something (the order of the points and of the
            // table's columns); `zip` can go anywhere.
            let mut entries = vec![format!("description: [{}]", list(self.sweep.iter().map(|s| q(s)).collect()))];
            if self.zip_titles {
                entries.push(format!("report.title: [{}]", list((0..self.sweep.len()).map(|i| format!("'t{i}'")).collect())));
                entries.push("zip: true".into());
            }
            y += &format!("sweep: {{{}}}  # the sweep\n", entries.join(", "));
        }
        match &self.title {
            Some(t) => y += &format!("report: {{include: [], title: {}}}\n", q(t)),
            None => y += "report: {}\n",
        }
        if let Some(d) = &self.description {
            y += &format!("description: {}\n", q(d));
        }
        y + "version: 1 # schema\n"
    }
}

/// Every planned stage's key, in plan order.
fn keys(path: &std::path::Path) -> Vec<String> {
    let e = photomatch::manifest::load(path).unwrap_or_else(|d| panic!("{d}\n{}", std::fs::read_to_string(path).unwrap()));
    let mut b = PlanBuilder::default();
    photomatch::stages::plan_experiment(&e, &mut b).unwrap();
    photomatch::dag::keys(b.nodes(), &mut StatCache::default()).into_iter().map(|k| k.unwrap().key.to_hex()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn valid_manifests_validate_and_formatting_changes_no_key(s in spec()) {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("e.yaml"), dir.path().join("sub/e.yaml"));
        std::fs::create_dir_all(b.parent().unwrap()).unwrap();
        std::fs::write(&a, s.block()).unwrap();
        std::fs::write(&b, s.flow()).unwrap();
        let (ka, kb) = (keys(&a), keys(&b));
        prop_assert_eq!(&ka, &kb);
        prop_assert_eq!(ka, keys(&a), "the same file gives the same keys again");
    }
}
