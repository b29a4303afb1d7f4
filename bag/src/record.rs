//! record (in progress)
use crate::BagError;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct RecordArgs {}

/// Run.
pub fn run(_a: RecordArgs) -> Result<(), BagError> {
    Err(BagError::Usage("not yet".into()))
}
