//! CoppeliaSim ZeroMQ remote API (protocol 2) messages: one CBOR map per ZeroMQ message.
//!
//! Requests are `{func, args, argsL, uuid}` (plus `ver`, `lang`, `timeout` on a client's first
//! message); replies are exactly one of `{ret: […]}`, `{err: "…"}` or `{func, args}` (a wait,
//! a resend or a callback), docs/protocols.md, CoppeliaSim §2. Pure: bytes in, values out.

use ciborium::Value;

/// A control word: the server is not done yet, answer `_*executed*_`.
pub const WAIT: &str = "_*wait*_";
/// A control word: the server was busy, send the same request again.
pub const REPEAT: &str = "_*repeat*_";
/// The client's answer to a wait or a callback.
pub const EXECUTED: &str = "_*executed*_";
/// The C++ client's goodbye.
pub const END: &str = "_*end*_";
/// What a v2 server answers a request without `uuid` (a protocol-1 client).
pub const VERSION_MISMATCH: &str =
    "The client ZeroMQ remote API version does not match CoppeliaSim's version";

/// Why bytes are not a remote-API message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MessageError {
    /// Not CBOR.
    #[error("not CBOR: {0}")]
    NotCbor(String),
    /// CBOR, but not a map of the expected shape.
    #[error("unexpected message shape: {0}")]
    Shape(String),
}

/// A decoded request (what the server reads).
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The function or control word; `None` for an `eval` or a malformed request.
    pub func: Option<String>,
    /// Positional arguments, exactly `argsL` of them when given (missing ones are null).
    pub args: Vec<Value>,
    /// The client's identity; `None` from a protocol-1 client.
    pub uuid: Option<String>,
    /// Seconds of silence after which the server may forget the client (first message).
    pub timeout: Option<u64>,
}

/// A decoded reply (what the client reads).
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Success: the return values (an empty map on the wire counts as none).
    Ret(Vec<Value>),
    /// The call failed.
    Err(String),
    /// Not an answer yet: `_*wait*_`, `_*repeat*_` or a callback name.
    Func {
        /// The control word or callback.
        name: String,
        /// Its arguments.
        args: Vec<Value>,
    },
    /// A protocol-1 reply (`success` without `ret`/`err`/`func`): the wrong CoppeliaSim.
    Legacy(String),
}

fn text(s: &str) -> Value {
    Value::Text(s.to_owned())
}

fn to_bytes(value: &Value) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    // Writing into a Vec cannot fail.
    let _ = ciborium::into_writer(value, &mut out);
    out
}

fn from_bytes(bytes: &[u8]) -> Result<Vec<(Value, Value)>, MessageError> {
    let value: Value = ciborium::from_reader(bytes).map_err(|e| MessageError::NotCbor(e.to_string()))?;
    match value {
        Value::Map(entries) => Ok(entries),
        other => Err(MessageError::Shape(format!("expected a map, got {other:?}"))),
    }
}

fn get<'a>(entries: &'a [(Value, Value)], key: &str) -> Option<&'a Value> {
    entries.iter().find(|(k, _)| matches!(k, Value::Text(t) if t == key)).map(|(_, v)| v)
}

/// A list that may come as an array or, empty, as a map (Lua's empty table).
pub fn as_list(value: &Value) -> Option<Vec<Value>> {
    match value {
        Value::Array(items) => Some(items.clone()),
        Value::Map(entries) if entries.is_empty() => Some(Vec::new()),
        Value::Tag(_, inner) => as_list(inner),
        _ => None,
    }
}

/// A number as f64: any float width, or an integer.
pub fn as_f64(value: &Value) -> Option<f64> {
    match value {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(i128::from(*i) as f64),
        Value::Tag(_, inner) => as_f64(inner),
        _ => None,
    }
}

/// An integer (a handle, a state).
pub fn as_i64(value: &Value) -> Option<i64> {
    match value {
        Value::Integer(i) => i64::try_from(i128::from(*i)).ok(),
        Value::Float(f) if f.fract() == 0.0 && f.is_finite() && f.abs() < 9e15 => Some(*f as i64),
        Value::Tag(_, inner) => as_i64(inner),
        _ => None,
    }
}

/// A text (or a byte string holding UTF-8).
pub fn as_text(value: &Value) -> Option<String> {
    match value {
        Value::Text(t) => Some(t.clone()),
        Value::Bytes(b) => String::from_utf8(b.clone()).ok(),
        Value::Tag(_, inner) => as_text(inner),
        _ => None,
    }
}

/// A value of a map, by text key.
pub fn field<'a>(value: &'a Value, key: &str) -> Option<&'a Value> {
    match value {
        Value::Map(entries) => get(entries, key),
        _ => None,
    }
}

/// Encodes a request; `first` adds `ver`, `lang` and `timeout` as the official client does.
pub fn encode_request(func: &str, args: &[Value], uuid: &str, first: Option<u64>) -> Vec<u8> {
    let mut entries = vec![
        (text("func"), text(func)),
        (text("args"), Value::Array(args.to_vec())),
        (text("argsL"), Value::Integer((args.len() as u64).into())),
        (text("uuid"), text(uuid)),
    ];
    if let Some(timeout) = first {
        entries.push((text("ver"), Value::Integer(2.into())));
        entries.push((text("lang"), text("rust")));
        entries.push((text("timeout"), Value::Integer(timeout.into())));
    }
    to_bytes(&Value::Map(entries))
}

/// Decodes a reply.
pub fn decode_reply(bytes: &[u8]) -> Result<Reply, MessageError> {
    let entries = from_bytes(bytes)?;
    if let Some(func) = get(&entries, "func") {
        let name = as_text(func).ok_or_else(|| MessageError::Shape("`func` is not a text".into()))?;
        let args = get(&entries, "args").and_then(as_list).unwrap_or_default();
        return Ok(Reply::Func { name, args });
    }
    if let Some(err) = get(&entries, "err") {
        return Ok(Reply::Err(as_text(err).unwrap_or_else(|| format!("{err:?}"))));
    }
    if let Some(ret) = get(&entries, "ret") {
        let values = as_list(ret).ok_or_else(|| MessageError::Shape(format!("`ret` is {ret:?}")))?;
        return Ok(Reply::Ret(values));
    }
    if get(&entries, "success").is_some() {
        let error = get(&entries, "error").and_then(as_text).unwrap_or_default();
        return Ok(Reply::Legacy(error));
    }
    Err(MessageError::Shape("a reply with none of `ret`, `err`, `func`".into()))
}

/// Decodes a request (the server side).
pub fn decode_request(bytes: &[u8]) -> Result<Request, MessageError> {
    let entries = from_bytes(bytes)?;
    let func = get(&entries, "func").and_then(as_text);
    let mut args = get(&entries, "args").and_then(as_list).unwrap_or_default();
    // Lua drops trailing nils, so `argsL` is the real count.
    if let Some(n) = get(&entries, "argsL").and_then(as_i64).and_then(|n| usize::try_from(n).ok()) {
        args.resize(n.min(1024), Value::Null);
    }
    Ok(Request {
        func,
        args,
        uuid: get(&entries, "uuid").and_then(as_text),
        timeout: get(&entries, "timeout").and_then(as_i64).and_then(|t| u64::try_from(t).ok()),
    })
}

/// Encodes a reply as the real server does: an empty `ret` is an empty map.
pub fn encode_reply(reply: &Reply) -> Vec<u8> {
    let value = match reply {
        Reply::Ret(values) if values.is_empty() => Value::Map(vec![(text("ret"), Value::Map(Vec::new()))]),
        Reply::Ret(values) => Value::Map(vec![(text("ret"), Value::Array(values.clone()))]),
        Reply::Err(message) => Value::Map(vec![(text("err"), text(message))]),
        Reply::Func { name, args } => {
            let args = if args.is_empty() { Value::Map(Vec::new()) } else { Value::Array(args.clone()) };
            Value::Map(vec![(text("func"), text(name)), (text("args"), args)])
        }
        Reply::Legacy(error) => {
            Value::Map(vec![(text("success"), Value::Bool(false)), (text("error"), text(error))])
        }
    };
    to_bytes(&value)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(text: &str) -> Vec<u8> {
        let digits: Vec<u8> = text.bytes().filter(u8::is_ascii_hexdigit).collect();
        digits.chunks(2).map(|p| u8::from_str_radix(std::str::from_utf8(p).unwrap(), 16).unwrap()).collect()
    }

    const UUID: &str = "5b2f7e0a-1c3d-4e5f-8a9b-0c1d2e3f4a5b";

    // docs/protocols.md, CoppeliaSim §10's worked examples.
    #[test]
    fn the_worked_examples_decode_as_documented() {
        assert_eq!(decode_reply(&hex("a1 63 726574 a0")).unwrap(), Reply::Ret(vec![]));
        assert_eq!(
            decode_reply(&hex("a1 63 726574 81 15")).unwrap(),
            Reply::Ret(vec![Value::Integer(21.into())])
        );
        let q = decode_reply(&hex("a1 63 726574 81 fb bff921fb54442d18")).unwrap();
        assert_eq!(q, Reply::Ret(vec![Value::Float(-std::f64::consts::FRAC_PI_2)]));
        let half = decode_reply(&hex("a1 63 726574 81 f9 3800")).unwrap();
        let Reply::Ret(values) = half else { panic!("not a ret") };
        assert_eq!(as_f64(&values[0]), Some(0.5), "a half float is a float");
        let wait = decode_reply(&hex("a2 64 66756e63 68 5f2a776169742a5f 64 61726773 a0")).unwrap();
        assert_eq!(wait, Reply::Func { name: WAIT.into(), args: vec![] });
        let err = hex(
            "a1 63 657272 78 34 4f626a65637420646f6573206e6f742065786973742e2028696e2066756e6374696f6e202773696d2e6765744f626a6563742729",
        );
        assert_eq!(
            decode_reply(&err).unwrap(),
            Reply::Err("Object does not exist. (in function 'sim.getObject')".into())
        );
        let legacy = encode_reply(&Reply::Legacy(VERSION_MISMATCH.into()));
        assert_eq!(&legacy[..10], &hex("a2 67 73756363657373 f4")[..]);
        assert_eq!(decode_reply(&legacy).unwrap(), Reply::Legacy(VERSION_MISMATCH.into()));
    }

    #[test]
    fn requests_carry_args_count_and_the_first_message_fields() {
        let first = encode_request("zmqRemoteApi.require", &[text("sim")], UUID, Some(600));
        let request = decode_request(&first).unwrap();
        assert_eq!(request.func.as_deref(), Some("zmqRemoteApi.require"));
        assert_eq!(request.args, vec![text("sim")]);
        assert_eq!(request.uuid.as_deref(), Some(UUID));
        assert_eq!(request.timeout, Some(600));
        // The official client's bytes for the same request (key order differs: irrelevant).
        let python = hex(
            "a7 64 66756e63 74 7a6d7152656d6f74654170692e72657175697265 64 61726773 81 63 73696d
             65 617267734c 01 64 75756964 78 24 35623266376530612d316333642d346535662d386139622d306331643265336634613562
             63 766572 02 64 6c616e67 66 707974686f6e 67 74696d656f7574 19 0258",
        );
        let theirs = decode_request(&python).unwrap();
        assert_eq!(
            (theirs.func, theirs.args, theirs.uuid, theirs.timeout),
            (request.func, request.args, request.uuid, Some(600))
        );
        let later = decode_request(&encode_request(
            "sim.setJointTargetPosition",
            &[Value::Integer(21.into()), Value::Float(-1.2)],
            UUID,
            None,
        ))
        .unwrap();
        assert_eq!(later.timeout, None);
        assert_eq!(later.args.len(), 2);
    }

    #[test]
    fn args_count_restores_trailing_nils_and_an_empty_map_is_an_empty_list() {
        let entries = vec![
            (text("func"), text("sim.getObject")),
            (text("args"), Value::Array(vec![text("/UR10")])),
            (text("argsL"), Value::Integer(2.into())),
            (text("uuid"), text(UUID)),
        ];
        let request = decode_request(&to_bytes(&Value::Map(entries))).unwrap();
        assert_eq!(request.args, vec![text("/UR10"), Value::Null]);
        assert_eq!(as_list(&Value::Map(vec![])), Some(vec![]));
        assert_eq!(as_i64(&Value::Float(21.0)), Some(21));
        assert!(decode_reply(&hex("a0")).is_err(), "a map with none of the keys");
        assert!(decode_reply(&hex("ff")).is_err());
        assert!(decode_reply(&hex("81 01")).is_err(), "not a map");
    }

    #[test]
    fn replies_encode_the_real_servers_way() {
        assert_eq!(encode_reply(&Reply::Ret(vec![])), hex("a1 63 726574 a0"));
        assert_eq!(encode_reply(&Reply::Ret(vec![Value::Integer(21.into())])), hex("a1 63 726574 81 15"));
        // ciborium writes the shortest exact float, like the server's Lua CBOR library.
        assert_eq!(encode_reply(&Reply::Ret(vec![Value::Float(0.5)])), hex("a1 63 726574 81 f9 3800"));
        assert_eq!(
            encode_reply(&Reply::Func { name: WAIT.into(), args: vec![] }),
            hex("a2 64 66756e63 68 5f2a776169742a5f 64 61726773 a0")
        );
    }
}
