//! The report stage: what a run measured ([`metrics`], the schema of `metrics.json`), as text
//! ([`markdown`]: `report.md` and the headline; [`table`]: `evaluate`'s table) and as
//! [`figures`]; [`loo`] is the schema and table of the ROM's leave-one-out; [`dof_spread`]
//! summarises an NMSE over the DOFs.

pub mod dof_spread;
pub mod figures;
pub mod loo;
pub mod markdown;
pub mod metrics;
pub mod table;
