//! fom-sim's load-case and dataset pipeline end to end, with the real solver and through the
//! command line. One integration binary; each file is one kind of check.

mod cli;
mod format;
mod generated;
mod shards;
