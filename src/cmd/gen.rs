//! `tunnel gen`: generate a tunnel and write its mesh (OBJ), its axis (CSV) and a top-view
//! plot (SVG).
//!
//! ```text
//! tunnel gen --shape double-s --radius 2 --section horseshoe --out ds.obj --axis ds.csv --plot ds.svg
//! tunnel gen --shape nodes --nodes mine.toml --roughness 0.2 --seed 3 --out mine.obj
//! tunnel gen --scenario rough-triple-s --out rough.obj --plot rough.svg
//! tunnel gen --network gallery-45 --route left --out g45.obj --axis g45.csv --plot g45.svg
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tunnel_sim::mesh::{Mesh, export_axis_csv, export_obj};
use tunnel_sim::network::{Preset, RouteKind, build_mesh};
use tunnel_sim::scenario::Scenario;
use tunnel_sim::tunnel::{NodeList, SectionShape, Shape, TunnelSpec, generate};
use tunnel_sim::world::World;

use tunnel_bench::plot::{TopView, write_top_view_svg};

/// Axis shapes of `--shape`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShapeArg {
    /// Straight along +x.
    Straight,
    /// One bend.
    Curve,
    /// Two opposite bends.
    S,
    /// Four alternating bends.
    DoubleS,
    /// Six alternating bends.
    TripleS,
    /// Figure-eight circuit (passes cross one above the other).
    Eight,
    /// Grown from the seed with bounded curvature.
    Random,
    /// Through the nodes of `--nodes FILE` (TOML or CSV).
    Nodes,
}

/// Cross-sections of `--section`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SectionArg {
    /// Circle of the radius.
    Circular,
    /// Circle cut by a flat floor (`--floor-depth`, default 0.7 × radius, below the axis).
    Horseshoe,
}

/// Routes of `--route`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RouteArg {
    /// On along the main passage.
    Straight,
    /// Into the left branch.
    Left,
    /// Into the right branch.
    Right,
}

impl RouteArg {
    /// The network's route kind.
    pub fn kind(self) -> RouteKind {
        match self {
            Self::Straight => RouteKind::Straight,
            Self::Left => RouteKind::Left,
            Self::Right => RouteKind::Right,
        }
    }
}

/// Arguments of `tunnel gen`.
#[derive(Debug, Clone, clap::Args)]
pub struct GenArgs {
    /// Shape of the axis.
    #[arg(long, value_enum, required_unless_present_any = ["scenario", "network"])]
    pub shape: Option<ShapeArg>,
    /// Use a named scenario's tunnel instead (straight, double-s, eight, rough-triple-s, bent).
    #[arg(long, conflicts_with_all = ["shape", "nodes"])]
    pub scenario: Option<String>,
    /// Mesh a tunnel network preset instead (t, y, x, gallery-45, gallery-90, chamber,
    /// chamber-ahead, dead-end); `--axis` gets the route's axis. Takes `--route`,
    /// `--grid-m`, `--roughness` and `--seed`.
    #[arg(long, conflicts_with_all = ["shape", "scenario", "nodes", "radius", "section",
        "floor_depth", "length", "turn_deg", "ring_step", "segments", "open_ends"])]
    pub network: Option<String>,
    /// The network route to write the axis of (default: straight, or the preset's first).
    #[arg(long, value_enum)]
    pub route: Option<RouteArg>,
    /// Spacing of the network's meshing grid, m (0.02–0.5, and fine enough for the
    /// narrowest passage; default 0.1).
    #[arg(long)]
    pub grid_m: Option<f64>,
    /// Node file (TOML or CSV) for `--shape nodes`.
    #[arg(long, required_if_eq("shape", "nodes"))]
    pub nodes: Option<PathBuf>,
    /// Wall radius, m.
    #[arg(long)]
    pub radius: Option<f64>,
    /// Cross-section.
    #[arg(long, value_enum)]
    pub section: Option<SectionArg>,
    /// Floor depth below the axis for the horseshoe section, m.
    #[arg(long)]
    pub floor_depth: Option<f64>,
    /// Roughness: peak wall displacement as a fraction of the radius (0–0.5; a
    /// network's 0–0.4).
    #[arg(long)]
    pub roughness: Option<f64>,
    /// Seed of the roughness noise and of the random shape.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Axis length, m (one lap for eight; default per shape).
    #[arg(long)]
    pub length: Option<f64>,
    /// Heading change of each bend, degrees (curve, s, double-s, triple-s).
    #[arg(long)]
    pub turn_deg: Option<f64>,
    /// Spacing of the mesh's vertex rings, m.
    #[arg(long)]
    pub ring_step: Option<f64>,
    /// Vertices per ring.
    #[arg(long)]
    pub segments: Option<usize>,
    /// Leave the ends of an open tunnel open instead of capping them.
    #[arg(long)]
    pub open_ends: bool,
    /// Mesh output (Wavefront OBJ).
    #[arg(long)]
    pub out: PathBuf,
    /// Axis output (CSV, one `x,y,z` per line).
    #[arg(long)]
    pub axis: Option<PathBuf>,
    /// Top-view plot output (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

impl GenArgs {
    /// The tunnel spec these arguments describe.
    pub fn spec(&self) -> Result<TunnelSpec> {
        if self.nodes.is_some() && !matches!(self.shape, Some(ShapeArg::Nodes)) {
            bail!("--nodes is for --shape nodes");
        }
        let mut spec = if let Some(name) = &self.scenario {
            Scenario::by_name(name)?.spec
        } else {
            let shape = match self.shape {
                Some(ShapeArg::Straight) => Shape::Straight,
                Some(ShapeArg::Curve) => Shape::Curve,
                Some(ShapeArg::S) => Shape::S,
                Some(ShapeArg::DoubleS) => Shape::DoubleS,
                Some(ShapeArg::TripleS) => Shape::TripleS,
                Some(ShapeArg::Eight) => Shape::Eight,
                Some(ShapeArg::Random) => Shape::Random,
                Some(ShapeArg::Nodes) => {
                    let Some(path) = &self.nodes else {
                        bail!("--shape nodes needs --nodes FILE")
                    };
                    Shape::Nodes(NodeList::read(path)?)
                }
                None => bail!("give --shape or --scenario"),
            };
            TunnelSpec::new(shape)
        };
        if let Some(r) = self.radius {
            spec.radius_m = r;
        }
        match self.section {
            Some(SectionArg::Circular) => spec.section = SectionShape::Circular,
            Some(SectionArg::Horseshoe) => {
                let floor_depth_m = self.floor_depth.unwrap_or(0.7 * spec.radius_m);
                spec.section = SectionShape::Horseshoe { floor_depth_m };
            }
            None => {
                if let (Some(d), SectionShape::Horseshoe { .. }) = (self.floor_depth, spec.section)
                {
                    spec.section = SectionShape::Horseshoe { floor_depth_m: d };
                }
            }
        }
        if let Some(x) = self.roughness {
            spec.roughness = x;
        }
        if let Some(s) = self.seed {
            spec.seed = s;
        }
        if let Some(l) = self.length {
            spec.length_m = l;
        }
        if let Some(t) = self.turn_deg {
            spec.turn_deg = t;
        }
        if let Some(r) = self.ring_step {
            spec.ring_step_m = r;
        }
        if let Some(n) = self.segments {
            spec.segments = n;
        }
        if self.open_ends {
            spec.cap_ends = false;
        }
        Ok(spec)
    }
}

/// Generates the tunnel and writes the requested files.
pub fn run(args: &GenArgs) -> Result<()> {
    if !args
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
    {
        bail!(
            "--out {}: tunnel gen writes Wavefront OBJ, so the file must end in .obj",
            args.out.display()
        );
    }
    if let Some(name) = &args.network {
        return run_network(args, name);
    }
    if args.route.is_some() || args.grid_m.is_some() {
        bail!("--route and --grid-m are for --network PRESET");
    }
    let spec = args.spec()?;
    let tunnel = generate(&spec).context("cannot generate the tunnel")?;
    export_obj(&tunnel.mesh, &args.out)?;
    print_mesh(&args.out, &tunnel.mesh);
    println!(
        "axis: {:.1} m{}, {} samples",
        tunnel.axis.length_m(),
        if tunnel.axis.is_closed() {
            " (closed circuit)"
        } else {
            ""
        },
        tunnel.axis.samples().len()
    );
    if let Some(path) = &args.axis {
        export_axis_csv(&tunnel.axis, path)?;
        println!("axis file: {}", path.display());
    }
    if let Some(path) = &args.plot {
        let world = World::from_tunnel(&tunnel)?;
        let view = TopView::from_world(&world, 0.5).context("generated tunnel has no axis")?;
        let title = format!(
            "{} tunnel, r = {} m, roughness {}, seed {}",
            spec.shape.name(),
            spec.radius_m,
            spec.roughness,
            spec.seed
        );
        write_top_view_svg(path, &view, &[], &title)?;
        println!("plot: {}", path.display());
    }
    Ok(())
}

/// `--network`: meshes the preset, writes the route's axis and plot, prints how to fly it.
fn run_network(args: &GenArgs, name: &str) -> Result<()> {
    let mut preset = Preset::by_name(name)?;
    if let Some(g) = args.grid_m {
        preset.spec.grid_m = g;
    }
    if let Some(x) = args.roughness {
        preset.spec.roughness = x;
    }
    if let Some(s) = args.seed {
        preset.spec.seed = s;
    }
    let kind = args.route.map_or(preset.default_route(), RouteArg::kind);
    let route = preset.route(kind)?;
    let started = std::time::Instant::now();
    let mesh = build_mesh(&preset.spec).context("cannot mesh the network")?;
    let build_s = started.elapsed().as_secs_f64();
    export_obj(&mesh, &args.out)?;
    print_mesh(&args.out, &mesh);
    println!(
        "meshed in {build_s:.2} s on a {} m grid",
        preset.spec.grid_m
    );
    println!("network {}: {}", preset.name, preset.description);
    println!("route {}: {:.1} m", kind.name(), route.axis.length_m());
    let [x, y, z, yaw] = route.start_xyz_yaw();
    let branch = match kind {
        RouteKind::Straight => String::new(),
        k => format!(" --branch {}", k.name()),
    };
    println!(
        "fly: --start={x:.3},{y:.3},{z:.3},{yaw:.6} --distance {:.1}{branch}",
        route.distance_m()
    );
    let marks: Vec<String> = route
        .junctions
        .iter()
        .map(|j| format!("{:.1} ({:?})", j.s_m, j.kind))
        .collect();
    if marks.is_empty() {
        println!("junctions: none");
    } else {
        println!("junctions at s (m along the route): {}", marks.join(", "));
    }
    if let Some(s) = route.dead_end_s_m {
        println!("dead end at s = {s:.1} m");
        println!(
            "the rings see the cap about one radius ahead: the stop holds it up to about \
             2 m/s in a 2 m tunnel (fly --speed 2, or from any speed with [ahead] \
             sight_limited = true); a flight that stops before it ends \"stopped before a wall\""
        );
    }
    if let Some(path) = &args.axis {
        export_axis_csv(&route.axis, path)?;
        println!("axis file: {}", path.display());
    }
    if let Some(path) = &args.plot {
        let world = World::new(&mesh, Some(route.axis.clone()))?;
        let view = TopView::from_world(&world, 0.5).context("the route has no axis")?;
        let title = format!("network {}, route {}", preset.name, kind.name());
        write_top_view_svg(path, &view, &[], &title)?;
        println!("plot: {}", path.display());
    }
    Ok(())
}

fn print_mesh(path: &std::path::Path, mesh: &Mesh) {
    println!(
        "mesh: {} ({} vertices, {} triangles, hash {:016x})",
        path.display(),
        mesh.vertices.len(),
        mesh.triangles.len(),
        mesh.content_hash()
    );
}
