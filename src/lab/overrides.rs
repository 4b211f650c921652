//! Command-line overrides of a study config (`--scale`, `--rate`), applied and validated like
//! config values, so a bad value names the config field it stands for.

use crate::error::{Error, Result};
use crate::lab::study::RunConfig;

/// Values that replace config fields for one command.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Overrides {
    /// Specimen scale (replaces `specimen.scale`).
    pub scale: Option<f64>,
    /// Axial strain rate [1/s] (replaces `test.axial_strain_rate_per_s`).
    pub rate: Option<f64>,
}

impl Overrides {
    /// Apply the overrides to `model` and validate it (a bad value names the config field).
    pub fn apply(&self, model: &mut RunConfig) -> Result<()> {
        refuse_scale_of_loaded_specimen(self.scale, model)?;
        if let Some(s) = self.scale {
            model.specimen.scale = s;
        }
        if let Some(r) = self.rate {
            model.test.axial_strain_rate_per_s = r;
        }
        model.validate().map(|_| ())
    }
}

/// `--scale` cannot apply to a specimen loaded from `specimen_path` (its size is fixed by the
/// file), so it is refused rather than recorded as applied.
pub fn refuse_scale_of_loaded_specimen(scale: Option<f64>, model: &RunConfig) -> Result<()> {
    match (scale, &model.specimen_path) {
        (Some(s), Some(p)) => Err(Error::Setup(format!(
            "--scale {s} does not apply: the config loads its specimen from {} \
             (`specimen_path`), whose size the file fixes; remove --scale, or remove \
             `specimen_path` to generate a specimen at that scale",
            p.display()
        ))),
        _ => Ok(()),
    }
}
