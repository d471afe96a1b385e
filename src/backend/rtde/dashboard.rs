//! A client of the controller's dashboard server (port 29999): one ASCII line per command,
//! one line per answer, after a greeting line.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

/// A dashboard connection.
#[derive(Debug)]
pub struct Dashboard {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Dashboard {
    /// Connects and reads the greeting (`Connected: Universal Robots Dashboard Server`).
    pub fn connect(addr: SocketAddr, timeout: Duration) -> std::io::Result<Self> {
        let stream = TcpStream::connect_timeout(&addr, timeout)?;
        stream.set_read_timeout(Some(timeout))?;
        let mut dashboard = Self { reader: BufReader::new(stream.try_clone()?), writer: stream };
        dashboard.line()?;
        Ok(dashboard)
    }

    fn line(&mut self) -> std::io::Result<String> {
        let mut line = String::new();
        if self.reader.read_line(&mut line)? == 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "the dashboard server closed",
            ));
        }
        Ok(line.trim_end().to_string())
    }

    /// Sends one command (`robotmode`, `safetymode`, `is in remote control`, …), returns the answer.
    pub fn command(&mut self, command: &str) -> std::io::Result<String> {
        self.writer.write_all(format!("{command}\n").as_bytes())?;
        self.line()
    }
}
