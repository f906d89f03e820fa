//! `tunnel train` until the root command wires it in: the same code
//! (`src/cmd/train.rs` of the root package), built as an example of this crate.
//!
//! `cargo run --release -p tunnel-models --example train_cli -- --data DIR --epochs 30 --out FILE.safetensors`

#[path = "../../src/cmd/train.rs"]
mod train;

use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: train::TrainArgs,
}

fn main() -> anyhow::Result<()> {
    train::run(&Cli::parse().args)
}
