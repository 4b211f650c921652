//! Input-deck generators for YADE and LIGGGHTS (being written).

/// Arguments of `rockdem deck`.
#[derive(Debug, clap::Args)]
pub struct DeckArgs {}

/// `rockdem deck`.
pub fn deck_command(_args: &DeckArgs) -> anyhow::Result<()> {
    anyhow::bail!("rockdem deck is not implemented yet")
}
