//! `platoon join CONFIG --connect ENDPOINT --vehicles A..B`: run some vehicles of a run
//! whose clock agent runs on another host.

use std::path::PathBuf;

use super::args::TlsArgs;
use super::CliError;
use crate::input::InputError;
use crate::plan::VehicleRange;

/// Arguments of `platoon join`.
#[derive(clap::Args, Debug, Clone)]
pub struct JoinArgs {
    /// The run's scenario config, as the clock agent's host has it (the hosts compare a
    /// hash of it and of the program version, and refuse to run together otherwise).
    pub config: PathBuf,
    /// Change a config value, as the run was started with (`--set tau=0.5`); any number.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The endpoint the run listens on (`platoon run --listen`): tcp/ADDR:PORT, or
    /// tls/ADDR:PORT with the --tls files.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: String,
    /// The vehicles this host runs (A..B: A to B, both included), as the run's
    /// `--remote-vehicles`.
    #[arg(long, value_name = "A..B")]
    pub vehicles: VehicleRange,
    /// This host's iceoryx2 domain (1 to 16 characters of a-z and 0-9): two domains on
    /// one machine stand in for two hosts. Default: the user's one domain.
    #[arg(long, value_name = "NAME")]
    pub domain: Option<String>,
    /// TLS files of this host.
    #[command(flatten)]
    pub tls: TlsArgs,
    /// (tests only) VEHICLE:FAULT — start that vehicle's first process misbehaving, as
    /// `run --fault`.
    #[arg(long, hide = true)]
    pub fault: Option<String>,
    /// (benchmarks only) Vehicles answer at once without solving.
    #[arg(long, hide = true)]
    pub trivial_controllers: bool,
}

/// Runs `platoon join`; returns the exit code.
pub fn run(args: &JoinArgs) -> Result<i32, CliError> {
    if let Some(domain) = &args.domain {
        if !platoon_wire::names::valid_domain(domain) {
            let why = format!("{domain:?}: 1 to 16 characters of a-z and 0-9");
            return Err(InputError::flag("--domain", why).into());
        }
        // Before any node or thread: this process and the vehicles it starts live in
        // the domain.
        std::env::set_var(platoon_wire::names::DOMAIN_VAR, domain);
    }
    let overrides = platoon_shared::config::overrides::parse_all(&args.set)?;
    let loaded = platoon_files::load_config_with(&args.config, &overrides)?;
    args.vehicles
        .check(loaded.config.vehicles)
        .map_err(|why| InputError::flag("--vehicles", why))?;
    linked::join(args, loaded)
}

/// The TLS files of `tls`, when given.
#[cfg(feature = "zenoh")]
pub(super) fn tls_files(tls: &TlsArgs) -> Option<crate::link::TlsFiles> {
    Some(crate::link::TlsFiles {
        ca: tls.tls_ca.clone()?,
        cert: tls.tls_cert.clone()?,
        key: tls.tls_key.clone()?,
    })
}

#[cfg(feature = "zenoh")]
mod linked {
    use super::*;
    use crate::link::join::{self, JoinError, JoinOptions};
    use crate::link::LinkError;

    pub(super) fn join(
        args: &JoinArgs,
        loaded: platoon_shared::config::LoadedConfig,
    ) -> Result<i32, CliError> {
        let options = JoinOptions {
            loaded,
            overrides: args.set.clone(),
            vehicles: args.vehicles,
            connect: args.connect.clone(),
            tls: tls_files(&args.tls),
            fault: args
                .fault
                .as_deref()
                .map(super::super::run::parse_fault)
                .transpose()?,
            trivial: args.trivial_controllers,
        };
        let terminate = platoon_wire::process::termination_flag();
        match join::join(&options, &terminate) {
            Ok(report) => {
                tracing::info!(
                    "run {}: over; {} vehicle restarts on this host",
                    report.run_id,
                    report.restarts
                );
                Ok(0)
            }
            Err(JoinError::Interrupted) => Ok(130),
            Err(JoinError::Link(LinkError::Input { flag, why })) => {
                Err(InputError::flag(flag, why).into())
            }
            Err(e) => Err(CliError::Link(e.to_string())),
        }
    }
}

#[cfg(not(feature = "zenoh"))]
mod linked {
    use super::*;

    pub(super) fn join(
        _: &JoinArgs,
        _: platoon_shared::config::LoadedConfig,
    ) -> Result<i32, CliError> {
        Err(InputError::flag("--connect", super::super::run::NO_LINK).into())
    }
}
