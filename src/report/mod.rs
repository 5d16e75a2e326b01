//! The per-experiment report: `report.html` (standalone, with images and plots) and
//! `summary.json`.
