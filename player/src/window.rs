//! Window mode (winit).

use crate::PlayerError;
use std::path::Path;

/// Open a window showing `file`.
pub fn run_window(file: &Path) -> Result<(), PlayerError> {
    let _ = file;
    Err(PlayerError::Window("not yet".into()))
}
