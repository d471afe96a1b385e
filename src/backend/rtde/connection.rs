//! A blocking RTDE client connection: handshake, recipes, and a reader thread for the stream.
//!
//! The control loop owns the connection on its own OS thread, so plain `std::net` sockets are
//! the right tool: the writer sends one input package per tick, a reader thread decodes output
//! packages as they arrive and keeps only the newest (the controller itself skips packages
//! when a client is slow, docs/protocols.md, RTDE §6).

use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::codec::{
    ClientPackage, CodecError, ControllerVersion, DataType, FieldType, HEADER_LEN, ServerPackage, Value,
    decode_values, encode_data,
};

/// How long the handshake may wait for each reply.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(2);

/// What went wrong on an RTDE connection.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RtdeError {
    /// The socket failed.
    #[error("{context} {addr}: {reason}")]
    Io {
        /// What was being done.
        context: &'static str,
        /// The peer.
        addr: SocketAddr,
        /// What the OS said.
        reason: String,
    },
    /// The peer broke the protocol.
    #[error("RTDE protocol error from {addr}: {reason}")]
    Protocol {
        /// The peer.
        addr: SocketAddr,
        /// What was wrong.
        reason: String,
    },
    /// The controller refused a request.
    #[error("the controller at {addr} refused {what}")]
    Refused {
        /// The peer.
        addr: SocketAddr,
        /// What it refused, and why.
        what: String,
    },
    /// Variables of a recipe are another client's (`IN_USE`).
    #[error(
        "the controller at {addr} refused the {recipe}: {} in use by another RTDE client or a fieldbus adapter; stop it or choose another register_base",
        names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
    )]
    InUse {
        /// The peer.
        addr: SocketAddr,
        /// Which recipe.
        recipe: &'static str,
        /// The variables in use, in the recipe's order.
        names: Vec<String>,
    },
    /// No output package arrived in time.
    #[error("no RTDE data from {addr} for {waited_ms} ms")]
    Silent {
        /// The peer.
        addr: SocketAddr,
        /// How long was waited.
        waited_ms: u64,
    },
    /// The stream ended.
    #[error("the RTDE connection to {addr} closed: {reason}")]
    Closed {
        /// The peer.
        addr: SocketAddr,
        /// Why.
        reason: String,
    },
}

/// An input recipe the controller accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct InputRecipe {
    /// Its id, to put in front of each input package.
    pub id: u8,
    /// Its types, in order.
    pub types: Vec<DataType>,
}

/// One output package, numbered, as the reader thread hands it over.
#[derive(Debug, Clone, Default)]
struct Package {
    /// Output packages received so far, this one included.
    count: u64,
    values: Vec<Value>,
}

/// How long before a package is due the consumer stops sleeping and polls (the OS wakes a
/// sleeper up to a few hundred microseconds late).
const POLL_MARGIN: Duration = Duration::from_micros(300);
/// How long past its due time the consumer keeps polling without sleeping.
const LATE_POLL: Duration = Duration::from_micros(500);
/// The sleep between polls of a late package.
const LATE_STEP: Duration = Duration::from_micros(100);

/// One RTDE connection, set up and (after [`start`](Self::start)) streaming.
#[derive(Debug)]
pub struct RtdeConnection {
    addr: SocketAddr,
    stream: TcpStream,
    version: ControllerVersion,
    output_types: Vec<DataType>,
    /// The newest package, handed over wait-free by the reader thread: neither side ever
    /// waits for the other (the control loop may run under SCHED_FIFO; the reader does not).
    packages: Option<triple_buffer::Output<Package>>,
    /// Why the stream ended, once it has.
    ended: Arc<OnceLock<String>>,
    /// The output recipe's period.
    period: Duration,
    /// When the consumer last took a new package.
    last_taken: Option<Instant>,
    reader: Option<JoinHandle<()>>,
    buffer: Vec<u8>,
}

fn io(context: &'static str, addr: SocketAddr) -> impl Fn(std::io::Error) -> RtdeError {
    move |e| RtdeError::Io { context, addr, reason: e.to_string() }
}

/// Reads one whole package (type, payload) from a blocking stream.
fn read_package(stream: &mut impl Read) -> std::io::Result<(u8, Vec<u8>)> {
    let mut header = [0u8; HEADER_LEN];
    stream.read_exact(&mut header)?;
    let size = u16::from_be_bytes([header[0], header[1]]) as usize;
    if size < HEADER_LEN {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            CodecError::SizeTooSmall(size as u16),
        ));
    }
    let mut payload = vec![0; size - HEADER_LEN];
    stream.read_exact(&mut payload)?;
    Ok((header[2], payload))
}

impl RtdeConnection {
    /// Connects and agrees on protocol version 2; reads the controller's version.
    pub fn connect(addr: SocketAddr, timeout: Duration) -> Result<Self, RtdeError> {
        let stream =
            TcpStream::connect_timeout(&addr, timeout).map_err(io("cannot connect to RTDE at", addr))?;
        stream.set_nodelay(true).map_err(io("cannot configure the socket to", addr))?;
        stream
            .set_read_timeout(Some(HANDSHAKE_TIMEOUT))
            .map_err(io("cannot configure the socket to", addr))?;
        let mut connection = Self {
            addr,
            stream,
            version: ControllerVersion { major: 0, minor: 0, bugfix: 0, build: 0 },
            output_types: Vec::new(),
            packages: None,
            ended: Arc::default(),
            period: Duration::from_millis(8),
            last_taken: None,
            reader: None,
            buffer: Vec::with_capacity(256),
        };
        match connection.request(&ClientPackage::RequestProtocolVersion(2))? {
            ServerPackage::ProtocolVersionAccepted(true) => {}
            ServerPackage::ProtocolVersionAccepted(false) => {
                return Err(RtdeError::Refused {
                    addr,
                    what: "RTDE protocol version 2 (a controller older than 3.3?)".into(),
                });
            }
            other => return Err(connection.unexpected("a protocol-version reply", &other)),
        }
        match connection.request(&ClientPackage::GetControllerVersion)? {
            ServerPackage::ControllerVersion(v) => connection.version = v,
            other => return Err(connection.unexpected("the controller version", &other)),
        }
        Ok(connection)
    }

    /// The controller's software version.
    pub fn version(&self) -> ControllerVersion {
        self.version
    }

    /// The peer's address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    fn unexpected(&self, wanted: &str, got: &ServerPackage) -> RtdeError {
        RtdeError::Protocol { addr: self.addr, reason: format!("expected {wanted}, got {got:?}") }
    }

    fn send(&mut self, package: &ClientPackage) -> Result<(), RtdeError> {
        let bytes =
            package.encode(2).map_err(|e| RtdeError::Protocol { addr: self.addr, reason: e.to_string() })?;
        self.stream.write_all(&bytes).map_err(io("cannot write to RTDE at", self.addr))
    }

    /// Sends a setup package and returns its reply, skipping text messages in between.
    fn request(&mut self, package: &ClientPackage) -> Result<ServerPackage, RtdeError> {
        self.send(package)?;
        loop {
            let (kind, payload) =
                read_package(&mut self.stream).map_err(io("no reply from RTDE at", self.addr))?;
            let reply = ServerPackage::decode(kind, &payload, 2)
                .map_err(|e| RtdeError::Protocol { addr: self.addr, reason: e.to_string() })?;
            match reply {
                ServerPackage::Text(text) => {
                    tracing::warn!(addr = %self.addr, message = %text.message, source = %text.source, "controller message");
                }
                // Data of an earlier recipe may still be in flight after a pause.
                ServerPackage::Data { .. } => {}
                reply => return Ok(reply),
            }
        }
    }

    fn check_types(
        &self,
        what: &'static str,
        names: &[&str],
        types: &[FieldType],
    ) -> Result<Vec<DataType>, RtdeError> {
        if types.len() != names.len() {
            return Err(RtdeError::Protocol {
                addr: self.addr,
                reason: format!("{what}: {} names sent, {} types returned", names.len(), types.len()),
            });
        }
        let in_use: Vec<String> = names
            .iter()
            .zip(types)
            .filter(|(_, t)| **t == FieldType::InUse)
            .map(|(n, _)| n.to_string())
            .collect();
        let mut known = Vec::with_capacity(types.len());
        for (name, t) in names.iter().zip(types) {
            match t {
                FieldType::Known(t) => known.push(*t),
                FieldType::NotFound => {
                    return Err(RtdeError::Refused {
                        addr: self.addr,
                        what: format!(
                            "{what}: the controller has no variable `{name}` (controller {})",
                            self.version
                        ),
                    });
                }
                FieldType::InUse => {
                    return Err(RtdeError::InUse { addr: self.addr, recipe: what, names: in_use });
                }
            }
        }
        Ok(known)
    }

    /// Sets up the output recipe at `frequency` Hz; returns its types.
    pub fn setup_outputs(&mut self, frequency: f64, names: &[&str]) -> Result<Vec<DataType>, RtdeError> {
        let package = ClientPackage::SetupOutputs {
            frequency: Some(frequency),
            names: names.iter().map(|n| n.to_string()).collect(),
        };
        match self.request(&package)? {
            ServerPackage::OutputsSetUp { types, .. } => {
                self.output_types = self.check_types("output recipe", names, &types)?;
                self.period = Duration::from_secs_f64(1.0 / frequency);
                Ok(self.output_types.clone())
            }
            other => Err(self.unexpected("an output-setup reply", &other)),
        }
    }

    /// Sets up one input recipe.
    pub fn setup_inputs(&mut self, names: &[&str]) -> Result<InputRecipe, RtdeError> {
        let package = ClientPackage::SetupInputs { names: names.iter().map(|n| n.to_string()).collect() };
        match self.request(&package)? {
            ServerPackage::InputsSetUp { recipe, types } => {
                let types = self.check_types("input recipe", names, &types)?;
                Ok(InputRecipe { id: recipe, types })
            }
            other => Err(self.unexpected("an input-setup reply", &other)),
        }
    }

    /// Starts the output stream and the thread that reads it.
    pub fn start(&mut self) -> Result<(), RtdeError> {
        match self.request(&ClientPackage::Start)? {
            ServerPackage::Started(true) => {}
            ServerPackage::Started(false) => {
                return Err(RtdeError::Refused { addr: self.addr, what: "to start streaming".into() });
            }
            other => return Err(self.unexpected("a start reply", &other)),
        }
        let mut stream = self.stream.try_clone().map_err(io("cannot clone the socket to", self.addr))?;
        stream.set_read_timeout(None).map_err(io("cannot configure the socket to", self.addr))?;
        let (mut input, output) = triple_buffer::TripleBuffer::new(&Package::default()).split();
        let ended = self.ended.clone();
        let types = self.output_types.clone();
        let addr = self.addr;
        let reader = std::thread::Builder::new()
            .name(format!("rtde-{addr}"))
            .spawn(move || read_stream(&mut stream, &types, &mut input, &ended))
            .map_err(io("cannot start the reader thread for", addr))?;
        self.reader = Some(reader);
        self.packages = Some(output);
        Ok(())
    }

    /// Sends one input package (into a buffer the connection reuses: no allocation per tick).
    pub fn send_inputs(&mut self, recipe: &InputRecipe, values: &[Value]) -> Result<(), RtdeError> {
        encode_data(recipe.id, &recipe.types, values, &mut self.buffer)
            .map_err(|e| RtdeError::Protocol { addr: self.addr, reason: e.to_string() })?;
        self.stream.write_all(&self.buffer).map_err(io("cannot write to RTDE at", self.addr))
    }

    /// Waits up to `timeout` for an output package newer than the `seen`-th; returns its
    /// number and what `decode` makes of its values (read in place, not copied). It takes no
    /// lock: it sleeps until shortly before the next package is due (the controller's clock
    /// paces the caller) and polls the reader's hand-over from there.
    pub fn next_output<T>(
        &mut self,
        seen: u64,
        timeout: Duration,
        decode: impl FnOnce(&[Value]) -> T,
    ) -> Result<(u64, T), RtdeError> {
        let deadline = Instant::now() + timeout;
        let Some(packages) = &mut self.packages else {
            return Err(RtdeError::Closed {
                addr: self.addr,
                reason: "the output stream was not started".into(),
            });
        };
        loop {
            packages.update();
            let package = packages.peek_output_buffer();
            let now = Instant::now();
            if package.count > seen {
                self.last_taken = Some(now);
                return Ok((package.count, decode(&package.values)));
            }
            if let Some(reason) = self.ended.get() {
                return Err(RtdeError::Closed { addr: self.addr, reason: reason.clone() });
            }
            if now >= deadline {
                return Err(RtdeError::Silent { addr: self.addr, waited_ms: timeout.as_millis() as u64 });
            }
            let due = self.last_taken.map_or(now, |t| t + self.period);
            let pause = if due > now + POLL_MARGIN {
                due - POLL_MARGIN - now
            } else if now < due + LATE_POLL {
                std::hint::spin_loop();
                continue;
            } else {
                LATE_STEP
            };
            std::thread::sleep(pause.min(deadline - now));
        }
    }
}

impl Drop for RtdeConnection {
    fn drop(&mut self) {
        // Unblocks the reader thread's read.
        let _ = self.stream.shutdown(Shutdown::Both);
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

/// The reader thread: decode every output package, hand the newest over.
fn read_stream(
    stream: &mut TcpStream,
    types: &[DataType],
    packages: &mut triple_buffer::Input<Package>,
    ended: &OnceLock<String>,
) {
    let mut count = 0;
    let reason = loop {
        let (kind, payload) = match read_package(stream) {
            Ok(package) => package,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                break "the controller closed it".to_string();
            }
            Err(e) => break e.to_string(),
        };
        match ServerPackage::decode(kind, &payload, 2) {
            Ok(ServerPackage::Data { body, .. }) => match decode_values(types, &body) {
                Ok(values) => {
                    count += 1;
                    packages.write(Package { count, values });
                }
                Err(e) => break format!("an output package does not match the recipe: {e}"),
            },
            Ok(ServerPackage::Text(text)) => {
                tracing::warn!(message = %text.message, source = %text.source, level = text.level, "controller message");
            }
            Ok(_) => {}
            Err(e) => break format!("undecodable package: {e}"),
        }
    };
    let _ = ended.set(reason);
}
