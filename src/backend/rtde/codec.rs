//! RTDE packages on the wire (protocol versions 1 and 2), both directions.
//!
//! A package is `size: u16 BE` (whole package, header included), `type: u8`, payload. Every
//! number is big-endian. This module is pure: it turns bytes into [`ClientPackage`] /
//! [`ServerPackage`] and back, and packs data-package values by their [`DataType`]; the
//! sockets live in `connection` (the client) and in `emulate::ur` (the controller).

use std::fmt;

/// Bytes of the package header (`size`, `type`).
pub const HEADER_LEN: usize = 3;

/// A package type code (the ASCII letter RTDE uses).
pub mod kind {
    /// `V`: request / accept a protocol version.
    pub const PROTOCOL_VERSION: u8 = b'V';
    /// `v`: the controller's software version.
    pub const CONTROLLER_VERSION: u8 = b'v';
    /// `M`: a text message.
    pub const TEXT_MESSAGE: u8 = b'M';
    /// `U`: a data package (outputs from the controller, inputs to it).
    pub const DATA: u8 = b'U';
    /// `O`: set up the output recipe.
    pub const SETUP_OUTPUTS: u8 = b'O';
    /// `I`: set up an input recipe.
    pub const SETUP_INPUTS: u8 = b'I';
    /// `S`: start streaming outputs.
    pub const START: u8 = b'S';
    /// `P`: pause streaming.
    pub const PAUSE: u8 = b'P';
}

/// Why bytes are not a valid RTDE package.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CodecError {
    /// The header's size is below the header itself.
    #[error("package size {0} is smaller than the 3-byte header")]
    SizeTooSmall(u16),
    /// The payload is shorter than the type requires.
    #[error("package `{kind}` payload too short: needs {needed} bytes, has {got}")]
    Truncated {
        /// The package type.
        kind: char,
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// Bytes left over after the payload's fields.
    #[error("package `{kind}` has {extra} unexpected trailing bytes")]
    Trailing {
        /// The package type.
        kind: char,
        /// How many.
        extra: usize,
    },
    /// A type code this side never receives.
    #[error("unexpected package type 0x{0:02x}")]
    UnexpectedType(u8),
    /// A text field that is not ASCII.
    #[error("package `{0}` holds a non-ASCII text")]
    NotAscii(char),
    /// A type name in a setup reply that RTDE does not define.
    #[error("unknown RTDE data type `{0}`")]
    UnknownDataType(String),
    /// A value does not match the type of its recipe slot.
    #[error("value {index} is a {got}, the recipe says {expected}")]
    WrongValueType {
        /// Position in the recipe.
        index: usize,
        /// Recipe type.
        expected: DataType,
        /// Value's type.
        got: DataType,
    },
    /// A package that would not fit the 16-bit size field.
    #[error("package of {0} bytes exceeds the 65535-byte limit")]
    TooLarge(usize),
}

/// An RTDE value type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// `BOOL`, one byte.
    Bool,
    /// `UINT8`.
    Uint8,
    /// `UINT32`.
    Uint32,
    /// `UINT64`.
    Uint64,
    /// `INT32`.
    Int32,
    /// `DOUBLE`.
    Double,
    /// `VECTOR3D`.
    Vector3d,
    /// `VECTOR6D`.
    Vector6d,
    /// `VECTOR6INT32`.
    Vector6Int32,
    /// `VECTOR6UINT32`.
    Vector6Uint32,
}

impl DataType {
    /// Every type, for parsing.
    pub const ALL: [Self; 10] = [
        Self::Bool,
        Self::Uint8,
        Self::Uint32,
        Self::Uint64,
        Self::Int32,
        Self::Double,
        Self::Vector3d,
        Self::Vector6d,
        Self::Vector6Int32,
        Self::Vector6Uint32,
    ];

    /// The name RTDE uses in setup replies.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bool => "BOOL",
            Self::Uint8 => "UINT8",
            Self::Uint32 => "UINT32",
            Self::Uint64 => "UINT64",
            Self::Int32 => "INT32",
            Self::Double => "DOUBLE",
            Self::Vector3d => "VECTOR3D",
            Self::Vector6d => "VECTOR6D",
            Self::Vector6Int32 => "VECTOR6INT32",
            Self::Vector6Uint32 => "VECTOR6UINT32",
        }
    }

    /// Packed size in bytes.
    pub fn size(self) -> usize {
        match self {
            Self::Bool | Self::Uint8 => 1,
            Self::Uint32 | Self::Int32 => 4,
            Self::Uint64 | Self::Double => 8,
            Self::Vector3d | Self::Vector6Int32 | Self::Vector6Uint32 => 24,
            Self::Vector6d => 48,
        }
    }

    fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

impl fmt::Display for DataType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One entry of a setup reply's type list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    /// The variable exists with this type.
    Known(DataType),
    /// No such variable (`NOT_FOUND`): the recipe is invalid.
    NotFound,
    /// An input owned by another client or a fieldbus (`IN_USE`): the recipe is invalid.
    InUse,
}

impl FieldType {
    fn name(self) -> &'static str {
        match self {
            Self::Known(t) => t.name(),
            Self::NotFound => "NOT_FOUND",
            Self::InUse => "IN_USE",
        }
    }

    fn parse(name: &str) -> Result<Self, CodecError> {
        match name {
            "NOT_FOUND" => Ok(Self::NotFound),
            "IN_USE" => Ok(Self::InUse),
            other => DataType::parse(other)
                .map(Self::Known)
                .ok_or_else(|| CodecError::UnknownDataType(other.into())),
        }
    }
}

/// One RTDE value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// `BOOL`.
    Bool(bool),
    /// `UINT8`.
    Uint8(u8),
    /// `UINT32`.
    Uint32(u32),
    /// `UINT64`.
    Uint64(u64),
    /// `INT32`.
    Int32(i32),
    /// `DOUBLE`.
    Double(f64),
    /// `VECTOR3D`.
    Vector3d([f64; 3]),
    /// `VECTOR6D`.
    Vector6d([f64; 6]),
    /// `VECTOR6INT32`.
    Vector6Int32([i32; 6]),
    /// `VECTOR6UINT32`.
    Vector6Uint32([u32; 6]),
}

impl Value {
    /// This value's type.
    pub fn data_type(&self) -> DataType {
        match self {
            Self::Bool(_) => DataType::Bool,
            Self::Uint8(_) => DataType::Uint8,
            Self::Uint32(_) => DataType::Uint32,
            Self::Uint64(_) => DataType::Uint64,
            Self::Int32(_) => DataType::Int32,
            Self::Double(_) => DataType::Double,
            Self::Vector3d(_) => DataType::Vector3d,
            Self::Vector6d(_) => DataType::Vector6d,
            Self::Vector6Int32(_) => DataType::Vector6Int32,
            Self::Vector6Uint32(_) => DataType::Vector6Uint32,
        }
    }

    /// Appends the packed big-endian bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Self::Bool(b) => out.push(u8::from(*b)),
            Self::Uint8(v) => out.push(*v),
            Self::Uint32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Self::Uint64(v) => out.extend_from_slice(&v.to_be_bytes()),
            Self::Int32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Self::Double(v) => out.extend_from_slice(&v.to_be_bytes()),
            Self::Vector3d(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Self::Vector6d(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Self::Vector6Int32(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Self::Vector6Uint32(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
        }
    }

    /// Reads one value of type `t` from the front of `bytes` (which holds at least `t.size()`).
    fn decode(t: DataType, bytes: &[u8]) -> Self {
        let mut r = Reader { bytes, at: 0 };
        match t {
            DataType::Bool => Self::Bool(r.u8() != 0),
            DataType::Uint8 => Self::Uint8(r.u8()),
            DataType::Uint32 => Self::Uint32(r.u32()),
            DataType::Uint64 => Self::Uint64(r.u64()),
            DataType::Int32 => Self::Int32(r.u32() as i32),
            DataType::Double => Self::Double(r.f64()),
            DataType::Vector3d => Self::Vector3d(std::array::from_fn(|_| r.f64())),
            DataType::Vector6d => Self::Vector6d(std::array::from_fn(|_| r.f64())),
            DataType::Vector6Int32 => Self::Vector6Int32(std::array::from_fn(|_| r.u32() as i32)),
            DataType::Vector6Uint32 => Self::Vector6Uint32(std::array::from_fn(|_| r.u32())),
        }
    }

    /// The value as a double, for numeric scalar types.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Self::Double(v) => Some(v),
            Self::Int32(v) => Some(f64::from(v)),
            Self::Uint32(v) => Some(f64::from(v)),
            Self::Uint8(v) => Some(f64::from(v)),
            Self::Bool(v) => Some(f64::from(u8::from(v))),
            Self::Uint64(v) => Some(v as f64),
            _ => None,
        }
    }
}

/// A cursor over bytes whose length was checked beforehand.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_be_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_be_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_be_bytes(self.take())
    }
}

/// Packs `values` into a data-package payload body (after the recipe id), checking each
/// against the recipe's types.
pub fn encode_values(types: &[DataType], values: &[Value], out: &mut Vec<u8>) -> Result<(), CodecError> {
    for (index, (t, v)) in types.iter().zip(values).enumerate() {
        if v.data_type() != *t {
            return Err(CodecError::WrongValueType { index, expected: *t, got: v.data_type() });
        }
        v.encode(out);
    }
    if types.len() != values.len() {
        return Err(CodecError::Truncated { kind: 'U', needed: types.len(), got: values.len() });
    }
    Ok(())
}

/// Writes a whole input data package (`U`, recipe id, values) into `out`, replacing what it
/// held: the per-tick send path reuses one buffer instead of allocating a package.
pub fn encode_data(
    recipe: u8,
    types: &[DataType],
    values: &[Value],
    out: &mut Vec<u8>,
) -> Result<(), CodecError> {
    out.clear();
    out.extend_from_slice(&[0, 0, kind::DATA, recipe]);
    encode_values(types, values, out)?;
    let size = u16::try_from(out.len()).map_err(|_| CodecError::TooLarge(out.len()))?;
    out[..2].copy_from_slice(&size.to_be_bytes());
    Ok(())
}

/// Unpacks a data-package body (after the recipe id) by the recipe's types.
pub fn decode_values(types: &[DataType], bytes: &[u8]) -> Result<Vec<Value>, CodecError> {
    let needed: usize = types.iter().map(|t| t.size()).sum();
    if bytes.len() < needed {
        return Err(CodecError::Truncated { kind: 'U', needed, got: bytes.len() });
    }
    if bytes.len() > needed {
        return Err(CodecError::Trailing { kind: 'U', extra: bytes.len() - needed });
    }
    let mut at = 0;
    Ok(types
        .iter()
        .map(|t| {
            let v = Value::decode(*t, &bytes[at..]);
            at += t.size();
            v
        })
        .collect())
}

/// An `M` text message (protocol 2 layout).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextMessage {
    /// The text.
    pub message: String,
    /// Who sent it.
    pub source: String,
    /// 0 exception, 1 error, 2 warning, 3 info.
    pub level: u8,
}

/// The controller's software version (`v` reply).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerVersion {
    /// 3 on CB3, 5 on e-Series, 10 on PolyScope X.
    pub major: u32,
    /// Minor.
    pub minor: u32,
    /// Bugfix.
    pub bugfix: u32,
    /// Build.
    pub build: u32,
}

impl ControllerVersion {
    /// Whether this is an e-Series (or later) controller: 500 Hz rather than CB3's 125 Hz.
    pub fn is_e_series(&self) -> bool {
        self.major >= 5
    }

    /// The controller's cycle rate (Hz).
    pub fn rate_hz(&self) -> f64 {
        if self.is_e_series() { 500.0 } else { 125.0 }
    }
}

impl fmt::Display for ControllerVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}.{}", self.major, self.minor, self.bugfix, self.build)
    }
}

/// A package a client sends to the controller.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientPackage {
    /// `V`: the protocol version wanted.
    RequestProtocolVersion(u16),
    /// `v`: what is the controller's version?
    GetControllerVersion,
    /// `O`: the output recipe; `frequency` (Hz) in protocol 2 only.
    SetupOutputs {
        /// Output rate (Hz), protocol 2.
        frequency: Option<f64>,
        /// Variable names, in order.
        names: Vec<String>,
    },
    /// `I`: an input recipe.
    SetupInputs {
        /// Variable names, in order.
        names: Vec<String>,
    },
    /// `S`.
    Start,
    /// `P`.
    Pause,
    /// `U`: input values for one recipe (the body still packed: only the recipe knows how).
    Data {
        /// Input recipe id.
        recipe: u8,
        /// Packed values.
        body: Vec<u8>,
    },
    /// `M`.
    Text(TextMessage),
}

/// A package the controller sends to a client.
#[derive(Debug, Clone, PartialEq)]
pub enum ServerPackage {
    /// `V` reply.
    ProtocolVersionAccepted(bool),
    /// `v` reply.
    ControllerVersion(ControllerVersion),
    /// `O` reply; the recipe id exists in protocol 2 only.
    OutputsSetUp {
        /// Recipe id (protocol 2).
        recipe: Option<u8>,
        /// One type per name.
        types: Vec<FieldType>,
    },
    /// `I` reply.
    InputsSetUp {
        /// Recipe id.
        recipe: u8,
        /// One type per name.
        types: Vec<FieldType>,
    },
    /// `S` reply.
    Started(bool),
    /// `P` reply.
    Paused(bool),
    /// `U`: output values (the body still packed).
    Data {
        /// Output recipe id (protocol 2).
        recipe: u8,
        /// Packed values.
        body: Vec<u8>,
    },
    /// `M`.
    Text(TextMessage),
}

/// One whole package found at the front of a buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawPackage<'a> {
    /// Its type code.
    pub kind: u8,
    /// Its payload.
    pub payload: &'a [u8],
    /// Bytes it takes, header included.
    pub len: usize,
}

/// Splits the next package off the front of `buf`: `Ok(None)` when it is not complete yet.
pub fn split_package(buf: &[u8]) -> Result<Option<RawPackage<'_>>, CodecError> {
    if buf.len() < HEADER_LEN {
        return Ok(None);
    }
    let size = u16::from_be_bytes([buf[0], buf[1]]);
    if (size as usize) < HEADER_LEN {
        return Err(CodecError::SizeTooSmall(size));
    }
    let size = size as usize;
    if buf.len() < size {
        return Ok(None);
    }
    Ok(Some(RawPackage { kind: buf[2], payload: &buf[HEADER_LEN..size], len: size }))
}

fn frame(kind: u8, payload: &[u8]) -> Result<Vec<u8>, CodecError> {
    let size = payload.len() + HEADER_LEN;
    let size16 = u16::try_from(size).map_err(|_| CodecError::TooLarge(size))?;
    let mut out = Vec::with_capacity(size);
    out.extend_from_slice(&size16.to_be_bytes());
    out.push(kind);
    out.extend_from_slice(payload);
    Ok(out)
}

fn exact(kind: u8, payload: &[u8], n: usize) -> Result<(), CodecError> {
    let kind = char::from(kind);
    match payload.len() {
        len if len < n => Err(CodecError::Truncated { kind, needed: n, got: len }),
        len if len > n => Err(CodecError::Trailing { kind, extra: len - n }),
        _ => Ok(()),
    }
}

fn at_least(kind: u8, payload: &[u8], n: usize) -> Result<(), CodecError> {
    if payload.len() < n {
        return Err(CodecError::Truncated { kind: char::from(kind), needed: n, got: payload.len() });
    }
    Ok(())
}

fn ascii(kind: u8, bytes: &[u8]) -> Result<String, CodecError> {
    if !bytes.is_ascii() {
        return Err(CodecError::NotAscii(char::from(kind)));
    }
    Ok(bytes.iter().map(|b| char::from(*b)).collect())
}

/// Splits a comma-separated name list, dropping empty names (ur_rtde ends its list with a comma).
fn names(kind: u8, bytes: &[u8]) -> Result<Vec<String>, CodecError> {
    Ok(ascii(kind, bytes)?.split(',').map(str::trim).filter(|n| !n.is_empty()).map(String::from).collect())
}

fn field_types(kind: u8, bytes: &[u8]) -> Result<Vec<FieldType>, CodecError> {
    names(kind, bytes)?.iter().map(|n| FieldType::parse(n)).collect()
}

fn join_types(types: &[FieldType]) -> String {
    types.iter().map(|t| t.name()).collect::<Vec<_>>().join(",")
}

fn encode_text(text: &TextMessage, version: u16) -> Vec<u8> {
    let mut p = Vec::new();
    if version >= 2 {
        let message = &text.message.as_bytes()[..text.message.len().min(255)];
        let source = &text.source.as_bytes()[..text.source.len().min(255)];
        p.push(message.len() as u8);
        p.extend_from_slice(message);
        p.push(source.len() as u8);
        p.extend_from_slice(source);
        p.push(text.level);
    } else {
        p.push(text.level);
        p.extend_from_slice(text.message.as_bytes());
    }
    p
}

fn decode_text(kind: u8, payload: &[u8], version: u16) -> Result<TextMessage, CodecError> {
    if version < 2 {
        at_least(kind, payload, 1)?;
        return Ok(TextMessage {
            message: ascii(kind, &payload[1..])?,
            source: String::new(),
            level: payload[0],
        });
    }
    at_least(kind, payload, 1)?;
    let m = payload[0] as usize;
    at_least(kind, payload, 1 + m + 1)?;
    let message = ascii(kind, &payload[1..1 + m])?;
    let s = payload[1 + m] as usize;
    exact(kind, payload, 1 + m + 1 + s + 1)?;
    let source = ascii(kind, &payload[2 + m..2 + m + s])?;
    Ok(TextMessage { message, source, level: payload[2 + m + s] })
}

impl ClientPackage {
    /// The framed bytes, for a connection speaking protocol `version`.
    pub fn encode(&self, version: u16) -> Result<Vec<u8>, CodecError> {
        match self {
            Self::RequestProtocolVersion(v) => frame(kind::PROTOCOL_VERSION, &v.to_be_bytes()),
            Self::GetControllerVersion => frame(kind::CONTROLLER_VERSION, &[]),
            Self::SetupOutputs { frequency, names } => {
                let mut p = Vec::new();
                if version >= 2 {
                    p.extend_from_slice(&frequency.unwrap_or(0.0).to_be_bytes());
                }
                p.extend_from_slice(names.join(",").as_bytes());
                frame(kind::SETUP_OUTPUTS, &p)
            }
            Self::SetupInputs { names } => frame(kind::SETUP_INPUTS, names.join(",").as_bytes()),
            Self::Start => frame(kind::START, &[]),
            Self::Pause => frame(kind::PAUSE, &[]),
            Self::Data { recipe, body } => {
                let mut p = Vec::with_capacity(1 + body.len());
                p.push(*recipe);
                p.extend_from_slice(body);
                frame(kind::DATA, &p)
            }
            Self::Text(text) => frame(kind::TEXT_MESSAGE, &encode_text(text, version)),
        }
    }

    /// Decodes one package's type and payload as the controller receives it.
    pub fn decode(kind: u8, payload: &[u8], version: u16) -> Result<Self, CodecError> {
        match kind {
            kind::PROTOCOL_VERSION => {
                exact(kind, payload, 2)?;
                Ok(Self::RequestProtocolVersion(u16::from_be_bytes([payload[0], payload[1]])))
            }
            kind::CONTROLLER_VERSION => exact(kind, payload, 0).map(|()| Self::GetControllerVersion),
            kind::SETUP_OUTPUTS if version >= 2 => {
                at_least(kind, payload, 8)?;
                let mut f = [0; 8];
                f.copy_from_slice(&payload[..8]);
                Ok(Self::SetupOutputs {
                    frequency: Some(f64::from_be_bytes(f)),
                    names: names(kind, &payload[8..])?,
                })
            }
            kind::SETUP_OUTPUTS => Ok(Self::SetupOutputs { frequency: None, names: names(kind, payload)? }),
            kind::SETUP_INPUTS => Ok(Self::SetupInputs { names: names(kind, payload)? }),
            kind::START => exact(kind, payload, 0).map(|()| Self::Start),
            kind::PAUSE => exact(kind, payload, 0).map(|()| Self::Pause),
            kind::DATA => {
                at_least(kind, payload, 1)?;
                Ok(Self::Data { recipe: payload[0], body: payload[1..].to_vec() })
            }
            kind::TEXT_MESSAGE => Ok(Self::Text(decode_text(kind, payload, version)?)),
            other => Err(CodecError::UnexpectedType(other)),
        }
    }
}

impl ServerPackage {
    /// The framed bytes, for a connection speaking protocol `version`.
    pub fn encode(&self, version: u16) -> Result<Vec<u8>, CodecError> {
        match self {
            Self::ProtocolVersionAccepted(ok) => frame(kind::PROTOCOL_VERSION, &[u8::from(*ok)]),
            Self::ControllerVersion(v) => {
                let mut p = Vec::with_capacity(16);
                for x in [v.major, v.minor, v.bugfix, v.build] {
                    p.extend_from_slice(&x.to_be_bytes());
                }
                frame(kind::CONTROLLER_VERSION, &p)
            }
            Self::OutputsSetUp { recipe, types } => {
                let mut p = Vec::new();
                if version >= 2 {
                    p.push(recipe.unwrap_or(1));
                }
                p.extend_from_slice(join_types(types).as_bytes());
                frame(kind::SETUP_OUTPUTS, &p)
            }
            Self::InputsSetUp { recipe, types } => {
                let mut p = vec![*recipe];
                p.extend_from_slice(join_types(types).as_bytes());
                frame(kind::SETUP_INPUTS, &p)
            }
            Self::Started(ok) => frame(kind::START, &[u8::from(*ok)]),
            Self::Paused(ok) => frame(kind::PAUSE, &[u8::from(*ok)]),
            Self::Data { recipe, body } => {
                let mut p = Vec::with_capacity(1 + body.len());
                if version >= 2 {
                    p.push(*recipe);
                }
                p.extend_from_slice(body);
                frame(kind::DATA, &p)
            }
            Self::Text(text) => frame(kind::TEXT_MESSAGE, &encode_text(text, version)),
        }
    }

    /// Decodes one package's type and payload as a client receives it.
    pub fn decode(kind: u8, payload: &[u8], version: u16) -> Result<Self, CodecError> {
        match kind {
            kind::PROTOCOL_VERSION => {
                exact(kind, payload, 1).map(|()| Self::ProtocolVersionAccepted(payload[0] != 0))
            }
            kind::CONTROLLER_VERSION => {
                exact(kind, payload, 16)?;
                let mut r = Reader { bytes: payload, at: 0 };
                Ok(Self::ControllerVersion(ControllerVersion {
                    major: r.u32(),
                    minor: r.u32(),
                    bugfix: r.u32(),
                    build: r.u32(),
                }))
            }
            kind::SETUP_OUTPUTS if version >= 2 => {
                at_least(kind, payload, 1)?;
                Ok(Self::OutputsSetUp { recipe: Some(payload[0]), types: field_types(kind, &payload[1..])? })
            }
            kind::SETUP_OUTPUTS => {
                Ok(Self::OutputsSetUp { recipe: None, types: field_types(kind, payload)? })
            }
            kind::SETUP_INPUTS => {
                at_least(kind, payload, 1)?;
                Ok(Self::InputsSetUp { recipe: payload[0], types: field_types(kind, &payload[1..])? })
            }
            kind::START => exact(kind, payload, 1).map(|()| Self::Started(payload[0] != 0)),
            kind::PAUSE => exact(kind, payload, 1).map(|()| Self::Paused(payload[0] != 0)),
            kind::DATA if version >= 2 => {
                at_least(kind, payload, 1)?;
                Ok(Self::Data { recipe: payload[0], body: payload[1..].to_vec() })
            }
            kind::DATA => Ok(Self::Data { recipe: 0, body: payload.to_vec() }),
            kind::TEXT_MESSAGE => Ok(Self::Text(decode_text(kind, payload, version)?)),
            other => Err(CodecError::UnexpectedType(other)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(text: &str) -> Vec<u8> {
        let digits: Vec<u8> = text.bytes().filter(u8::is_ascii_hexdigit).collect();
        digits
            .chunks(2)
            .map(|pair| u8::from_str_radix(std::str::from_utf8(pair).unwrap(), 16).unwrap())
            .collect()
    }

    fn split(bytes: &[u8]) -> (u8, &[u8]) {
        let raw = split_package(bytes).unwrap().unwrap();
        assert_eq!(raw.len, bytes.len());
        (raw.kind, raw.payload)
    }

    // The worked example of docs/protocols.md, RTDE §5, byte for byte (its joints are ±1.5708, not ±π/2).
    #[test]
    #[allow(clippy::approx_constant)]
    fn the_worked_example_encodes_and_decodes_byte_for_byte() {
        assert_eq!(ClientPackage::RequestProtocolVersion(2).encode(1).unwrap(), hex("00 05 56 00 02"));
        assert_eq!(ServerPackage::ProtocolVersionAccepted(true).encode(1).unwrap(), hex("00 04 56 01"));
        assert_eq!(ClientPackage::GetControllerVersion.encode(2).unwrap(), hex("00 03 76"));
        let version = ControllerVersion { major: 3, minor: 15, bugfix: 8, build: 0 };
        let v = hex("00 13 76 00000003 0000000f 00000008 00000000");
        assert_eq!(ServerPackage::ControllerVersion(version).encode(2).unwrap(), v);
        let (kind, payload) = split(&v);
        assert_eq!(
            ServerPackage::decode(kind, payload, 2).unwrap(),
            ServerPackage::ControllerVersion(version)
        );

        let setup =
            hex("00 1d 4f 40 5f 40 00 00 00 00 00 74 69 6d 65 73 74 61 6d 70 2c 61 63 74 75 61 6c 5f 71");
        let outputs = ClientPackage::SetupOutputs {
            frequency: Some(125.0),
            names: vec!["timestamp".into(), "actual_q".into()],
        };
        assert_eq!(outputs.encode(2).unwrap(), setup);
        let (kind, payload) = split(&setup);
        assert_eq!(ClientPackage::decode(kind, payload, 2).unwrap(), outputs);

        let reply = hex("00 13 4f 01 44 4f 55 42 4c 45 2c 56 45 43 54 4f 52 36 44");
        let types = vec![FieldType::Known(DataType::Double), FieldType::Known(DataType::Vector6d)];
        assert_eq!(
            ServerPackage::OutputsSetUp { recipe: Some(1), types: types.clone() }.encode(2).unwrap(),
            reply
        );
        let (kind, payload) = split(&reply);
        assert_eq!(
            ServerPackage::decode(kind, payload, 2).unwrap(),
            ServerPackage::OutputsSetUp { recipe: Some(1), types }
        );

        assert_eq!(ClientPackage::Start.encode(2).unwrap(), hex("00 03 53"));
        assert_eq!(ServerPackage::Started(true).encode(2).unwrap(), hex("00 04 53 01"));

        let data = hex(
            "00 3c 55 01 40 29 00 00 00 00 00 00 00 00 00 00 00 00 00 00 bf f9 21 ff 2e 48 e8 a7
             3f f9 21 ff 2e 48 e8 a7 bf f9 21 ff 2e 48 e8 a7 bf f9 21 ff 2e 48 e8 a7 00 00 00 00 00 00 00 00",
        );
        let (kind, payload) = split(&data);
        let ServerPackage::Data { recipe, body } = ServerPackage::decode(kind, payload, 2).unwrap() else {
            panic!("not a data package")
        };
        assert_eq!(recipe, 1);
        let values = decode_values(&[DataType::Double, DataType::Vector6d], &body).unwrap();
        assert_eq!(values[0], Value::Double(12.5));
        let Value::Vector6d(q) = values[1] else { panic!("not a vector") };
        assert_eq!(q[1], -1.5708);
        assert_eq!(q[2], 1.5708);
        let mut again = Vec::new();
        encode_values(&[DataType::Double, DataType::Vector6d], &values, &mut again).unwrap();
        assert_eq!(ServerPackage::Data { recipe: 1, body: again }.encode(2).unwrap(), data);

        let inputs = hex("00 31 49")
            .into_iter()
            .chain(*b"input_int_register_24,input_double_register_24")
            .collect::<Vec<_>>();
        let names = vec!["input_int_register_24".to_string(), "input_double_register_24".to_string()];
        assert_eq!(ClientPackage::SetupInputs { names }.encode(2).unwrap(), inputs);
        let input_reply = hex("00 10 49 01").into_iter().chain(*b"INT32,DOUBLE").collect::<Vec<_>>();
        let types = vec![FieldType::Known(DataType::Int32), FieldType::Known(DataType::Double)];
        assert_eq!(ServerPackage::InputsSetUp { recipe: 1, types }.encode(2).unwrap(), input_reply);

        let mut body = Vec::new();
        encode_values(
            &[DataType::Int32, DataType::Double],
            &[Value::Int32(7), Value::Double(0.25)],
            &mut body,
        )
        .unwrap();
        let input_data = hex("00 10 55 01 00 00 00 07 3f d0 00 00 00 00 00 00");
        assert_eq!(ClientPackage::Data { recipe: 1, body }.encode(2).unwrap(), input_data);
        let mut reused = vec![0xaa; 40];
        encode_data(
            1,
            &[DataType::Int32, DataType::Double],
            &[Value::Int32(7), Value::Double(0.25)],
            &mut reused,
        )
        .unwrap();
        assert_eq!(reused, input_data, "the reusable-buffer encoder writes the same package");
        assert_eq!(ClientPackage::Pause.encode(2).unwrap(), hex("00 03 50"));
        assert_eq!(ServerPackage::Paused(true).encode(2).unwrap(), hex("00 04 50 01"));
    }

    #[test]
    fn framing_waits_for_whole_packages_and_refuses_impossible_sizes() {
        let two = [hex("00 04 56 01"), hex("00 04 53 01")].concat();
        assert_eq!(split_package(&two[..3]).unwrap(), None);
        let raw = split_package(&two).unwrap().unwrap();
        assert_eq!(raw, RawPackage { kind: b'V', payload: &[1u8][..], len: 4 });
        assert_eq!(split_package(&two[raw.len..]).unwrap().unwrap().kind, b'S');
        assert_eq!(split_package(&hex("00 02 56")), Err(CodecError::SizeTooSmall(2)));
        assert_eq!(split_package(&hex("00 05 56 01")).unwrap(), None);
    }

    #[test]
    fn ur_rtde_trailing_comma_and_unknown_names_are_understood() {
        let mut payload = 125.0f64.to_be_bytes().to_vec();
        payload.extend_from_slice(b"timestamp,actual_q,");
        let ClientPackage::SetupOutputs { names, .. } = ClientPackage::decode(b'O', &payload, 2).unwrap()
        else {
            panic!("not an O")
        };
        assert_eq!(names, ["timestamp", "actual_q"]);
        let reply = ServerPackage::decode(b'O', b"\x01DOUBLE,NOT_FOUND", 2).unwrap();
        assert_eq!(
            reply,
            ServerPackage::OutputsSetUp {
                recipe: Some(1),
                types: vec![FieldType::Known(DataType::Double), FieldType::NotFound]
            }
        );
        assert_eq!(
            ServerPackage::decode(b'I', b"\x00IN_USE", 2).unwrap(),
            ServerPackage::InputsSetUp { recipe: 0, types: vec![FieldType::InUse] }
        );
        assert!(matches!(ServerPackage::decode(b'O', b"\x01FLOAT", 2), Err(CodecError::UnknownDataType(_))));
    }

    #[test]
    fn wrong_lengths_and_types_are_errors_not_panics() {
        assert!(matches!(ServerPackage::decode(b'v', &[0; 15], 2), Err(CodecError::Truncated { .. })));
        assert!(matches!(ServerPackage::decode(b'V', &[1, 1], 2), Err(CodecError::Trailing { .. })));
        assert!(matches!(ClientPackage::decode(b'O', &[0; 7], 2), Err(CodecError::Truncated { .. })));
        assert!(matches!(ClientPackage::decode(b'Z', &[], 2), Err(CodecError::UnexpectedType(b'Z'))));
        assert!(matches!(ClientPackage::decode(b'M', &[5, b'a'], 2), Err(CodecError::Truncated { .. })));
        assert!(matches!(ClientPackage::decode(b'I', &[0xff], 2), Err(CodecError::NotAscii('I'))));
        assert!(matches!(decode_values(&[DataType::Vector6d], &[0; 47]), Err(CodecError::Truncated { .. })));
        assert!(matches!(decode_values(&[DataType::Int32], &[0; 5]), Err(CodecError::Trailing { .. })));
        let mut out = Vec::new();
        assert!(matches!(
            encode_values(&[DataType::Int32], &[Value::Double(1.0)], &mut out),
            Err(CodecError::WrongValueType { index: 0, .. })
        ));
        let huge = ClientPackage::SetupInputs { names: vec!["x".repeat(70_000)] };
        assert!(matches!(huge.encode(2), Err(CodecError::TooLarge(_))));
    }

    #[test]
    fn every_type_round_trips_with_its_declared_size() {
        let values = [
            Value::Bool(true),
            Value::Uint8(200),
            Value::Uint32(0xdead_beef),
            Value::Uint64(u64::MAX - 1),
            Value::Int32(-5),
            Value::Double(-0.125),
            Value::Vector3d([1.0, -2.0, 3.5]),
            Value::Vector6d([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
            Value::Vector6Int32([-1, 2, -3, 4, -5, 253]),
            Value::Vector6Uint32([1, 2, 3, 4, 5, u32::MAX]),
        ];
        let types: Vec<DataType> = values.iter().map(Value::data_type).collect();
        let mut body = Vec::new();
        encode_values(&types, &values, &mut body).unwrap();
        assert_eq!(body.len(), types.iter().map(|t| t.size()).sum::<usize>());
        assert_eq!(decode_values(&types, &body).unwrap(), values);
        for t in DataType::ALL {
            assert_eq!(DataType::parse(t.name()), Some(t));
        }
    }

    #[test]
    fn text_messages_in_both_versions() {
        let text = TextMessage { message: "hello".into(), source: "urmotion".into(), level: 3 };
        for version in [1, 2] {
            let bytes = ServerPackage::Text(text.clone()).encode(version).unwrap();
            let (kind, payload) = split(&bytes);
            let ServerPackage::Text(back) = ServerPackage::decode(kind, payload, version).unwrap() else {
                panic!("not a text")
            };
            assert_eq!(back.message, "hello");
            assert_eq!(back.level, 3);
        }
    }
}
