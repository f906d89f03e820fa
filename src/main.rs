//! `tunnel`: fly the paper's tunnels in closed loop, run the executive or the
//! plant alone, and generate tunnels; with the `training` feature (default),
//! make the CNN's dataset, train it and evaluate it.

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

mod cmd;

#[derive(Debug, Parser)]
#[command(
    name = "tunnel",
    version,
    about = "Localization-free tunnel traversal with tilted LiDARs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly a scenario in closed loop: plant and executive as two processes over iceoryx2.
    Fly(cmd::fly::FlyArgs),
    /// Run the executive alone (deployment, hardware in the loop).
    Exec(cmd::exec::ExecArgs),
    /// Re-run a recorded flight's frames on its inputs and compare every output, bit for bit.
    Replay(cmd::replay::ReplayArgs),
    /// Choose the branch the executive takes at the junctions ahead (straight, left, right).
    Branch(cmd::branch::BranchArgs),
    /// Run the simulator plant alone.
    Sim(cmd::sim::SimArgs),
    /// Drive one Hokuyo SCIP 2.0 LiDAR and publish its sweeps.
    Lidar(cmd::lidar::LidarArgs),
    /// Fault campaign: fly a scenario once per injected fault and judge each against the safety case.
    Faults(cmd::faults::FaultsArgs),
    /// Generate a tunnel: mesh (OBJ), axis (CSV) and a top-view plot (SVG).
    Gen(cmd::r#gen::GenArgs),
    #[cfg(feature = "training")]
    /// Make the yaw CNN's training set in the simulator.
    Dataset(cmd::dataset::DatasetArgs),
    #[cfg(feature = "training")]
    /// Train the yaw CNN on a dataset and save its weights.
    Train(cmd::train::TrainArgs),
    #[cfg(feature = "training")]
    /// Evaluate the CNN and geometric yaw estimators on a held-out tunnel.
    EvalYaw(cmd::eval_yaw::EvalYawArgs),
    #[cfg(feature = "training")]
    /// Fit the CNN's output calibration on training-generator poses and store it in the manifest.
    CalibrateYaw(cmd::calibrate_yaw::CalibrateYawArgs),
    /// Jitter and latency certification run: executive against the real-time plant, evidence files.
    Certify(cmd::certify::CertifyArgs),
    /// Flight-controller bridge: the executive's commands to a PX4/ArduPilot autopilot over MAVLink, its attitude and IMU to the bus.
    Bridge(cmd::bridge::BridgeArgs),
    /// Measure platform noise: how often a busy thread is held off the CPU, and how much of it is charged to its CPU time.
    Noise(cmd::noise::NoiseArgs),
    /// Check the board before a flight: kernel, CPU isolation, real-time limits, clock, weights, sensors, autopilot, noise.
    Preflight(cmd::preflight::PreflightArgs),
}

fn main() -> Result<()> {
    // Colour only on a terminal: a log file or the journal gets plain text.
    use std::io::IsTerminal;
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .init();
    // Negative numbers are values, not flags (`--speed -1` is then refused by
    // the command's own check, and `--start -50,0,1,0` is a start pose).
    let matches = Cli::command()
        .mut_subcommands(|c| c.allow_negative_numbers(true))
        .get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    match cli.command {
        Command::Fly(a) => cmd::fly::run(&a),
        Command::Exec(a) => cmd::exec::run(&a),
        Command::Replay(a) => cmd::replay::run(&a),
        Command::Branch(a) => cmd::branch::run(&a),
        Command::Sim(a) => cmd::sim::run(&a),
        Command::Lidar(a) => cmd::lidar::run(&a),
        Command::Faults(a) => cmd::faults::run(&a),
        Command::Gen(a) => cmd::r#gen::run(&a),
        #[cfg(feature = "training")]
        Command::Dataset(a) => cmd::dataset::run(&a),
        #[cfg(feature = "training")]
        Command::Train(a) => cmd::train::run(&a),
        #[cfg(feature = "training")]
        Command::EvalYaw(a) => cmd::eval_yaw::run(&a),
        #[cfg(feature = "training")]
        Command::CalibrateYaw(a) => cmd::calibrate_yaw::run(&a),
        Command::Certify(a) => cmd::certify::run(&a),
        Command::Noise(a) => cmd::noise::run(&a),
        Command::Bridge(a) => cmd::bridge::run(&a),
        Command::Preflight(a) => cmd::preflight::run(&a),
    }
}
