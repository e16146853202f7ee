//! fom-sim's load-case and dataset pipeline end to end, with the real solver and through the
//! command line. One integration binary; each file is one kind of check.

mod cli;
mod format;
mod generated;
mod shards;

use std::collections::BTreeMap;
use std::path::Path;

/// Every file below `dir`, by path relative to it, with its bytes: two dataset folders are the
/// same dataset when their trees are equal.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}
