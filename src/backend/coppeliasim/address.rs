//! `coppeliasim://HOST:PORT?timeout_ms=…&base=…`: where the simulator is.

use std::time::Duration;

/// Where CoppeliaSim's ZeroMQ remote API listens, and how to find the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct CoppeliaSimAddress {
    /// Host.
    pub host: String,
    /// Port (23000: CoppeliaSim's default for its first instance).
    pub port: u16,
    /// Every call must be answered within this.
    pub timeout: Duration,
    /// Path of the robot's base object (`/UR10`).
    pub base: String,
}

impl CoppeliaSimAddress {
    /// Parses a `coppeliasim://` URL; the error says which part is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        let url =
            url::Url::parse(text).map_err(|e| format!("`{text}`: {e}; expected coppeliasim://HOST:PORT"))?;
        if url.scheme() != "coppeliasim" {
            return Err(format!("`{text}`: expected the scheme coppeliasim://"));
        }
        let host = url.host_str().filter(|h| !h.is_empty()).ok_or_else(|| format!("`{text}`: no host"))?;
        if !matches!(url.path(), "" | "/") {
            return Err(format!("`{text}`: no path expected; the robot's path goes in ?base=/UR10"));
        }
        let mut address = Self {
            host: host.trim_start_matches('[').trim_end_matches(']').to_owned(),
            port: url.port().unwrap_or(23000),
            timeout: Duration::from_millis(2000),
            base: "/UR10".into(),
        };
        for (key, value) in url.query_pairs() {
            match key.as_ref() {
                "timeout_ms" => {
                    let ms = value.parse::<u64>().ok().filter(|ms| (10..=60_000).contains(ms));
                    let ms = ms.ok_or_else(|| format!("`{text}`: timeout_ms={value} must be 10..=60000"))?;
                    address.timeout = Duration::from_millis(ms);
                }
                "base" if value.starts_with('/') && value.len() > 1 => address.base = value.into_owned(),
                "base" => return Err(format!("`{text}`: base={value} must be an object path such as /UR10")),
                other => return Err(format!("`{text}`: unknown setting `{other}`; known: timeout_ms, base")),
            }
        }
        Ok(address)
    }

    /// The ZeroMQ endpoint.
    pub fn endpoint(&self) -> String {
        if self.host.contains(':') {
            format!("tcp://[{}]:{}", self.host, self.port)
        } else {
            format!("tcp://{}:{}", self.host, self.port)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_settings() {
        let a = CoppeliaSimAddress::parse("coppeliasim://127.0.0.1:23000").unwrap();
        assert_eq!((a.endpoint().as_str(), a.base.as_str()), ("tcp://127.0.0.1:23000", "/UR10"));
        let b =
            CoppeliaSimAddress::parse("coppeliasim://sim.local?timeout_ms=500&base=/UR10%5B1%5D").unwrap();
        assert_eq!((b.port, b.timeout, b.base.as_str()), (23000, Duration::from_millis(500), "/UR10[1]"));
        assert!(CoppeliaSimAddress::parse("coppeliasim://h/x").unwrap_err().contains("?base="));
        assert!(
            CoppeliaSimAddress::parse("coppeliasim://h?nope=1").unwrap_err().contains("known: timeout_ms")
        );
        assert!(CoppeliaSimAddress::parse("coppeliasim://h?base=UR10").unwrap_err().contains("object path"));
        assert!(
            CoppeliaSimAddress::parse("coppeliasim://h?timeout_ms=0").unwrap_err().contains("10..=60000")
        );
    }
}
