//! `wlppm vehicle modes VEHICLE [--json]` — a vehicle's natural modes, to check a preset or a
//! user's own vehicle before a study (docs/model.md §5; [`wlppm::vehicle::modes`]).

use std::path::Path;

use super::{Verbosity, EXIT_OK};
use wlppm::vehicle::modes::{vehicle_modes, VehicleMode};
use wlppm::vehicle::{articulated, PitchPlaneVehicle, QuarterCar};

/// Arguments of `wlppm vehicle`.
#[derive(Debug, clap::Args)]
#[command(about = "Inspect a vehicle model: its natural modes")]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    Modes(ModesArgs),
}

/// Arguments of `wlppm vehicle modes`.
#[derive(Debug, clap::Args)]
#[command(
    about = "Natural frequencies, damping ratios and descriptions of a vehicle's modes",
    long_about = "Natural modes of a vehicle model, every tyre in contact (linear model; leaf friction \
                  left out): undamped natural frequency, the damping ratio of the damped system's \
                  matching eigenvalue beside the modal ratio ψᵀCψ/2ω, and what moves (body bounce or \
                  pitch, axle hop, or the axles of a load-sharing group against each other).\n\n\
                  VEHICLE is a preset (tractor-semitrailer-steel, tractor-semitrailer-air, \
                  tractor-semitrailer-steel-friction, quarter-car-steel, quarter-car-air) or a TOML \
                  or JSON file holding one pitch-plane model, with the fields of a study file's \
                  [fleets.articulated.model] (bodies, couplings, axle_groups; STUDY_FILE.md).",
    after_help = "Examples:\n  wlppm vehicle modes tractor-semitrailer-steel\n  \
                  wlppm vehicle modes tractor-semitrailer-air --json\n  wlppm vehicle modes my_truck.toml"
)]
pub struct ModesArgs {
    /// A preset name or a file with a pitch-plane model (TOML or JSON).
    pub vehicle: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The vehicle presets the command knows (articulated ones and the paper's quarter-cars).
const QUARTER_CARS: &[&str] = &["quarter-car-steel", "quarter-car-air"];

fn load(name: &str) -> anyhow::Result<PitchPlaneVehicle> {
    if let Some(v) = articulated::preset(name) {
        return Ok(v);
    }
    match name {
        "quarter-car-steel" => return Ok(PitchPlaneVehicle::from_quarter_car(&QuarterCar::steel())),
        "quarter-car-air" => return Ok(PitchPlaneVehicle::from_quarter_car(&QuarterCar::air())),
        _ => {}
    }
    let path = Path::new(name);
    if !path.exists() {
        let known: Vec<&str> = articulated::PRESETS.iter().chain(QUARTER_CARS).copied().collect();
        return Err(wlppm::Error::input(
            name,
            "VEHICLE",
            "is neither a vehicle preset nor an existing file",
            Some(&format!("give one of {} or the path of a TOML/JSON model", known.join(", "))),
        )
        .into());
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| wlppm::Error::input(name, "VEHICLE", format!("cannot be read: {e}"), None))?;
    let parsed: Result<PitchPlaneVehicle, String> = if name.ends_with(".json") {
        serde_json::from_str(&text).map_err(|e| e.to_string())
    } else {
        toml::from_str(&text).map_err(|e| e.to_string())
    };
    let vehicle = parsed.map_err(|e| {
        wlppm::Error::input(
            name,
            "model",
            format!("is not a pitch-plane model: {}", e.trim()),
            Some("give bodies, couplings and axle_groups as in a study file's [fleets.articulated.model]"),
        )
    })?;
    vehicle.validate(name, "")?;
    Ok(vehicle)
}

/// Runs the subcommand.
pub fn run(args: Args, _v: Verbosity) -> anyhow::Result<i32> {
    let Command::Modes(args) = args.command;
    let vehicle = load(&args.vehicle)?;
    let modes = vehicle_modes(&vehicle)?;
    let asm = vehicle.assemble()?;
    if args.json {
        let axles: Vec<serde_json::Value> = asm
            .axles
            .iter()
            .map(
                |a| serde_json::json!({ "name": a.name, "position_m": a.position_m, "static_load_n": a.static_load_n }),
            )
            .collect();
        let out = serde_json::json!({
            "vehicle": args.vehicle,
            "coordinates": asm.dof_names,
            "axles": axles,
            "modes": modes,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(EXIT_OK);
    }
    println!(
        "{}: {} coordinates, {} axles, one side of the vehicle, every tyre in contact",
        args.vehicle,
        asm.dofs(),
        asm.axles.len()
    );
    println!("{}", table(&modes));
    Ok(EXIT_OK)
}

fn table(modes: &[VehicleMode]) -> String {
    let mut s =
        format!("{:>4}  {:>8}  {:>8}  {:>6}  {:>7}  {}\n", "mode", "f (Hz)", "f_d (Hz)", "ζ", "ζ modal", "what moves");
    for (i, m) in modes.iter().enumerate() {
        s.push_str(&format!(
            "{:>4}  {:>8.3}  {:>8.3}  {:>6.3}  {:>7.3}  {}\n",
            i + 1,
            m.frequency_hz,
            m.damped_frequency_hz,
            m.damping_ratio,
            m.modal_damping_ratio,
            m.description
        ));
    }
    s.push_str("f: undamped natural frequency; f_d, ζ: the damped system's eigenvalue; ζ modal = ψᵀCψ/2ω");
    s
}
