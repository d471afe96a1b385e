//! `urmotion emulate ur`: runs the UR controller emulator until a signal.

use tokio_util::sync::CancellationToken;
use urmotion::emulate::ur::{EmulatorConfig, run as run_ur};
use urmotion::kinematics::Joints;
use urmotion::model::RobotModel;

use super::Peer;

/// Runs a peer; `Err` is a message for the user.
pub(crate) fn run(peer: Peer) -> Result<(), String> {
    let Peer::Ur { listen, model, rtde_port, script_port, dashboard_port, joints } = peer;
    let model = RobotModel::named(&model).map_err(|e| e.to_string())?;
    let initial = match joints {
        Some(q) if q.iter().all(|x| x.is_finite()) => Joints::from_column_slice(&q),
        Some(_) => return Err("--joints: six finite numbers (rad)".into()),
        None => Joints::from(model.home()),
    };
    let config = EmulatorConfig { listen, rtde_port, script_port, dashboard_port, model, initial };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the runtime: {e}"))?;
    runtime.block_on(async move {
        let shutdown = CancellationToken::new();
        let stop = shutdown.clone();
        tokio::spawn(async move {
            super::serve::shutdown_signal().await;
            stop.cancel();
        });
        run_ur(config, shutdown, |bound, controller| {
            let version = controller.version();
            let family = if version.is_e_series() { "e-Series" } else { "CB3" };
            tracing::info!(model = controller.model().name(), %version, family, "UR controller emulator");
            // The first line on stdout says where, so scripts and tests can wait for it.
            #[allow(clippy::print_stdout)]
            {
                println!(
                    "urmotion emulate ur listening rtde={} script={} dashboard={} model={} version={version}",
                    bound.rtde,
                    bound.script,
                    bound.dashboard,
                    controller.model().name()
                );
            }
        })
        .await
        .map_err(|e| format!("cannot listen on {listen}: {e}"))
    })
}
