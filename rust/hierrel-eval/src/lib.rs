//! # hierrel-eval
//!
//! Scores generated rooms against a reference set with every metric of the paper:
//! the geometric ones come from [`hierrel_scene::metrics`] (no libtorch); this crate
//! adds the image metrics on the FID-protocol renders — feature [`backbone`]s and
//! FID / KID / SCA ([`image_metrics`]) — and the full evaluation with its tables,
//! plots and marked contact sheet ([`report`]).

pub mod backbone;
pub mod image_metrics;
pub mod report;
