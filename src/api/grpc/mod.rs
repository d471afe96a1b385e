//! The gRPC face of the sessions (tonic): the `urmotion.v1.Motion` service ([`service`]), its
//! conversions to and from domain types ([`convert`]), the standard health service and server
//! reflection (v1 and v1alpha).

pub mod convert;
pub mod service;

use std::future::Future;

use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;

pub use convert::status_of;
use pb::motion_server::MotionServer;
pub use service::MotionService;

use super::AppState;

/// The generated protobuf types and service traits.
#[allow(missing_docs, unreachable_pub, clippy::all, clippy::pedantic)]
pub mod pb {
    tonic::include_proto!("urmotion.v1");

    /// The encoded descriptor set of `motion.proto`, for server reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        include_bytes!(concat!(env!("OUT_DIR"), "/urmotion_descriptor.bin"));
}

/// Serves the `Motion` service, health and reflection on `listener` until `shutdown`.
pub async fn serve_grpc(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), tonic::transport::Error> {
    serve_grpc_tls(listener, state, shutdown, None).await
}

/// [`serve_grpc`], over TLS when an identity is given.
pub async fn serve_grpc_tls(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
    identity: Option<&super::tls::TlsIdentity>,
) -> Result<(), tonic::transport::Error> {
    let (health_reporter, health) = tonic_health::server::health_reporter();
    health_reporter.set_serving::<MotionServer<MotionService>>().await;
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .map_err(|e| {
            tracing::error!(%e, "reflection v1");
            e
        });
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha();
    let token = state.shutdown().clone();
    let mut builder = tonic::transport::Server::builder();
    if let Some(identity) = identity {
        let identity = tonic::transport::Identity::from_pem(&identity.cert_pem, &identity.key_pem);
        builder = builder.tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))?;
    }
    let mut router = builder.add_service(health).add_service(MotionServer::new(MotionService::new(state)));
    if let Ok(v1) = reflection_v1 {
        router = router.add_service(v1);
    }
    if let Ok(v1alpha) = reflection_v1alpha {
        router = router.add_service(v1alpha);
    }
    router
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), async move {
            shutdown.await;
            token.cancel();
        })
        .await
}
