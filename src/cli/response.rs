//! `wlppm response FILE.json` — layered-elastic responses (docs/model.md §5).

use std::path::PathBuf;

use super::{Verbosity, EXIT_OK};
use wlppm::response::request::Request;

/// Arguments of `wlppm response`.
#[derive(Debug, clap::Args)]
#[command(
    about = "Layered-elastic (Burmister) responses under a uniform circular load, as JSON",
    long_about = "Stresses, strains and vertical displacement in a stack of fully bonded linear-elastic \
                  layers on a semi-infinite subgrade under a uniform circular load (axisymmetric \
                  Burmister solution, Hankel integrals by graded Gauss-Legendre panels).\n\n\
                  Input (SI, MPa): {\"layers\":[{\"thickness_m\",\"modulus_mpa\",\"poisson\"},…,\
                  {\"modulus_mpa\",\"poisson\"}],\"load\":{\"radius_m\",\"pressure_mpa\"},\
                  \"points\":[{\"r_m\",\"z_m\",\"layer\"}]}. The last layer is the subgrade (no thickness); \
                  `layer` is the 0-based layer whose solution applies, which picks the side of an \
                  interface. Poisson's ratio in (0, 0.5]; 0.5 (incompressible) is allowed.\n\n\
                  Output on stdout: {\"points\":[{\"r_m\",\"z_m\",\"layer\",\"u_z_m\",\"sigma_z_mpa\",\
                  \"sigma_r_mpa\",\"sigma_t_mpa\",\"eps_z\",\"eps_r\",\"eps_t\"}]}, tension positive, z and \
                  u_z positive downward.",
    after_help = "Example:\n  cat > pave.json <<'JSON'\n  {\"layers\": [{\"thickness_m\": 0.25, \"modulus_mpa\": 11800, \"poisson\": 0.4},\n              \
                  {\"thickness_m\": 0.2, \"modulus_mpa\": 100, \"poisson\": 0.3},\n              \
                  {\"modulus_mpa\": 40, \"poisson\": 0.4}],\n   \"load\": {\"radius_m\": 0.135, \"pressure_mpa\": 0.857},\n   \
                  \"points\": [{\"r_m\": 0, \"z_m\": 0.25, \"layer\": 0}, {\"r_m\": 0, \"z_m\": 0.45, \"layer\": 2}]}\n  JSON\n  \
                  wlppm response pave.json"
)]
pub struct Args {
    /// Request file (JSON, see above).
    pub file: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args, v: Verbosity) -> anyhow::Result<i32> {
    let source = args.file.display().to_string();
    // Library errors already carry file, field and fix; flatten them to one message (the I/O
    // variant would otherwise repeat its source in the printed chain).
    let flat = |e: wlppm::Error| anyhow::anyhow!(e.to_string());
    let text = std::fs::read_to_string(&args.file).map_err(|e| flat(wlppm::Error::io(&args.file, e)))?;
    let request = Request::from_json(&text, &source).map_err(flat)?;
    let (output, work) = request.solve(&source).map_err(flat)?;
    if v == Verbosity::Verbose {
        eprintln!(
            "{source}: {} layers, {} points; {} wavenumbers, {} layer solves, {} Bessel evaluations",
            request.structure.layer_count(),
            request.points.len(),
            work.wavenumbers,
            work.layer_solves,
            work.bessel
        );
    }
    println!("{}", serde_json::to_string(&output)?);
    Ok(EXIT_OK)
}
