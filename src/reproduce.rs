//! placeholder
use std::path::Path;
pub fn run(_out: &Path) -> Result<String, crate::error::OutputError> { Ok(String::new()) }
