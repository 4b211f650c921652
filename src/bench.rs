//! `rockdem bench`: engine timing on a specimen file (placeholder, being written).

/// Arguments of `rockdem bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {}

/// Run the benchmark.
pub fn run(_args: &BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("rockdem bench is not implemented yet")
}
