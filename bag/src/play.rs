//! play (in progress)
use crate::BagError;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct PlayArgs {}

/// Run.
pub fn run(_a: PlayArgs) -> Result<(), BagError> {
    Err(BagError::Usage("not yet".into()))
}
