//! Camera calibration from chart photographs: reading images, locating patches, the
//! response curve, and spectral sensitivities.

pub mod accuracy;
pub mod band;
pub mod basis;
pub mod bracket;
pub mod calibration;
pub mod cameras;
pub mod chart;
pub mod colour_matrix;
pub mod families;
pub mod grid;
pub mod homography;
pub mod illumination;
pub mod joint_response;
pub mod misfit;
pub mod model_selection;
pub mod mosaic;
pub mod photo;
pub mod qp;
pub mod raw;
pub mod refine;
pub mod response;
pub mod response_fit;
pub mod sensitivity_fit;
pub mod smoothness_floor;
pub mod synth;
pub mod synthetic_cameras;
#[cfg(test)]
mod testdata;
