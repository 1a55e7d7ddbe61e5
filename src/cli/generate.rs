//! `fenestra generate`: a building model drawn at random from a seed, as
//! a TOML file to simulate, edit or keep as a fixture.

use std::path::PathBuf;

use clap::Args;
use fenestra::building::Building;

use crate::cli::Failure;

#[derive(Args)]
pub struct GenerateArgs {
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where to write the model (protocol/building.md).
    #[arg(short, long)]
    out: PathBuf,
}

pub fn run(args: GenerateArgs) -> Result<(), Failure> {
    let building = Building::generated(args.seed);
    let text = toml::to_string(&building).map_err(Failure::runtime)?;
    let header = format!(
        "# {}: `fenestra generate --seed {}`\n",
        building.name, args.seed
    );
    std::fs::write(&args.out, header + &text)
        .map_err(|e| Failure::runtime(anyhow::anyhow!("{}: {e}", args.out.display())))
}
