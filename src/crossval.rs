//! Cross-validation of rockdem against YADE and LIGGGHTS (being written).

/// Arguments of `rockdem crossval`.
#[derive(Debug, clap::Args)]
pub struct CrossvalArgs {}

/// `rockdem crossval`.
pub fn run(_args: &CrossvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("rockdem crossval is not implemented yet")
}
