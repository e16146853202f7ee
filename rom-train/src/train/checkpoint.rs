//! Checkpoints: atomic JSON files of a training stage's full state, so an interrupted run
//! resumes after its last finished epoch and a diverging one keeps its last good epoch.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::io::write_atomic;

/// A stage's state with the fingerprint of the run that produced it.
#[derive(Serialize, Deserialize)]
pub struct Checkpoint<T> {
    /// Identifies configuration and data; a mismatch refuses to resume.
    pub fingerprint: String,
    /// The state.
    pub state: T,
}

/// Saves `state` under `fingerprint`.
pub fn save<T: Serialize>(path: &Path, fingerprint: &str, state: &T) -> Result<(), Error> {
    let c = Checkpoint {
        fingerprint: fingerprint.to_string(),
        state,
    };
    let text = serde_json::to_string(&c).map_err(|e| Error::Model(e.to_string()))?;
    write_atomic(path, text.as_bytes())
}

/// Loads a checkpoint if `path` exists; errors if it belongs to a different run.
pub fn load<T: DeserializeOwned>(path: &Path, fingerprint: &str) -> Result<Option<T>, Error> {
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let c: Checkpoint<T> = serde_json::from_str(&text)
        .map_err(|e| Error::Model(format!("checkpoint {}: {e}", path.display())))?;
    if c.fingerprint != fingerprint {
        return Err(Error::Model(format!(
            "checkpoint {} was written for another configuration or dataset; \
             delete it or choose another output directory",
            path.display()
        )));
    }
    Ok(Some(c.state))
}
