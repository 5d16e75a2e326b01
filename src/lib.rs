//! photomatch: calibrate a camera from a ColorChecker photograph, render the photographed
//! scene spectrally through that camera, compare render and photograph, report why they
//! agree or not; reproducibly, with every stage content-hashed and cached.
//!
//! Data flows one way: [`manifest`] (typed, checked YAML) → [`dag`] (the plan of stages and
//! their keys) → [`stages`] (each a [`stage::Stage`]) → [`cache`] (content-addressed
//! outputs) → [`report`]. The physics lives in libraries that know nothing of the pipeline:
//! [`spectrum`] (spectra and colorimetry), [`photometric`] (IES luminaire files), [`render`]
//! (the path tracer), [`calibrate`] (camera response and sensitivities) and [`compare`]
//! (render against photograph, with the render's noise in view), [`fit`] (a swept parameter
//! fitted to a metric); [`plot`] draws the x–y
//! figures stages put in their reports; [`archive`] keeps each experiment's results per git
//! commit, to list, compare and rerun them; every file a user names is opened through
//! [`userfile`]; [`progress`] is what a long stage counts, shown as a bar or a log line.

#![warn(missing_docs)]

pub mod archive;
pub mod cache;
pub mod calibrate;
pub mod compare;
pub mod dag;
pub mod fit;
pub mod manifest;
pub mod photometric;
pub mod plot;
pub mod progress;
pub mod render;
pub mod report;
pub mod spectrum;
pub mod stage;
pub mod stages;
pub mod userfile;
