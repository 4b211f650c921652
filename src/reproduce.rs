//! `rockdem reproduce`: the paper's study re-run with rockdem (being written).

/// Arguments of `rockdem reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {}

/// Run it.
pub fn run(_args: &ReproduceArgs) -> anyhow::Result<()> {
    anyhow::bail!("rockdem reproduce is not implemented yet")
}
