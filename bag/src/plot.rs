//! plot (in progress)
use crate::BagError;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {}

/// Run.
pub fn run(_a: PlotArgs) -> Result<(), BagError> {
    Err(BagError::Usage("not yet".into()))
}
