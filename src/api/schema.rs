//! JSON Schema details the derive cannot state: nested fixed lengths, joint ranges, model names.
//! What a schema cannot say (a rotation is proper, a quaternion has unit norm, a target is within
//! reach, a duration is long enough for the speed limits) the handlers check and answer `422`.

use utoipa::openapi::schema::{ArrayBuilder, KnownFormat, ObjectBuilder, SchemaFormat, Type};
use utoipa::openapi::{Array, Object};

fn number() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::Number)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
}

fn exactly(n: usize, items: impl Into<utoipa::openapi::schema::ArrayItems>) -> ArrayBuilder {
    ArrayBuilder::new().items(items).min_items(Some(n)).max_items(Some(n))
}

/// [`rotation_rows`], or `null` (not given).
pub fn optional_rotation_rows(description: &str) -> Array {
    exactly(3, exactly(3, number()))
        .schema_type(utoipa::openapi::schema::SchemaType::from_iter([Type::Array, Type::Null]))
        .description(Some(description))
        .build()
}

/// One Server-Sent Event of the state stream: its name, and its `data`, a JSON document
/// (`StateView` for `state`, `MoveView` for `move`, `{"skipped": n}` for `lagged`).
pub fn server_sent_event() -> Object {
    ObjectBuilder::new()
        .property(
            "event",
            ObjectBuilder::new().schema_type(Type::String).enum_values(Some(["state", "move", "lagged"])),
        )
        .property(
            "data",
            ObjectBuilder::new()
                .schema_type(Type::String)
                .content_media_type("application/json")
                .description(Some("`StateView`, `MoveView` or `{\"skipped\": n}` as JSON")),
        )
        .required("event")
        .required("data")
        .build()
}

/// Six joint targets inside every model's position limits, ±2π rad.
pub fn joint_targets() -> Array {
    let limit = std::f64::consts::TAU;
    exactly(6, number().minimum(Some(-limit)).maximum(Some(limit))).build()
}

/// Up to 64 joint waypoints, each six joints within ±2π rad, or `null` (not given).
pub fn joint_waypoints() -> Array {
    let limit = std::f64::consts::TAU;
    ArrayBuilder::new()
        .items(exactly(6, number().minimum(Some(-limit)).maximum(Some(limit))))
        .min_items(Some(1))
        .max_items(Some(crate::motion::path::MAX_WAYPOINTS))
        .schema_type(utoipa::openapi::schema::SchemaType::from_iter([Type::Array, Type::Null]))
        .build()
}

/// One of the models urmotion knows.
pub fn model_name() -> Object {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(crate::model::catalog::MODELS.iter().map(|m| m.name)))
        .default(Some("ur10".into()))
        .description(Some("Model name (default `ur10`)."))
        .build()
}

/// A TCP, UR's pose vector: six numbers, a position within 1 m of the flange and a rotation
/// vector of at most a full turn (the norms are checked by the handler).
pub fn tcp() -> Array {
    let turn = std::f64::consts::TAU;
    exactly(6, number().minimum(Some(-turn)).maximum(Some(turn)))
        .description(Some(
            "`[x, y, z, rx, ry, rz]` from the flange: |(x, y, z)| ≤ 1 m, |(rx, ry, rz)| ≤ 2π rad",
        ))
        .build()
}

/// [`tcp`], or `null` (the flange).
pub fn optional_tcp() -> Array {
    let turn = std::f64::consts::TAU;
    exactly(6, number().minimum(Some(-turn)).maximum(Some(turn)))
        .schema_type(utoipa::openapi::schema::SchemaType::from_iter([Type::Array, Type::Null]))
        .description(Some("`[x, y, z, rx, ry, rz]` from the flange (default the flange): |(x, y, z)| ≤ 1 m, |(rx, ry, rz)| ≤ 2π rad"))
        .build()
}
