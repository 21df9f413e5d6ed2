//! Where a link listens or connects, and its Zenoh session config.

use std::path::PathBuf;

/// A failure of the link between hosts.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// An endpoint or a TLS file was refused.
    #[error("{flag}: {why}")]
    Input {
        /// The flag at fault.
        flag: &'static str,
        /// Why.
        why: String,
    },
    /// The Zenoh session or the link could not be set up.
    #[error("link: {0}")]
    Setup(String),
    /// iceoryx2 on this host.
    #[error(transparent)]
    Iox(#[from] platoon_wire::iox::IoxError),
}

/// The certificates of a TLS (mutual TLS) link: each host presents its certificate and
/// checks the other's against the CA.
#[derive(Clone, Debug)]
pub struct TlsFiles {
    /// The CA certificate both hosts' certificates are signed by (PEM).
    pub ca: PathBuf,
    /// This host's certificate (PEM).
    pub cert: PathBuf,
    /// This host's private key (PEM).
    pub key: PathBuf,
}

/// The one endpoint of this host's side of a link.
#[derive(Clone, Debug)]
pub enum Endpoints {
    /// Listen on this endpoint (`platoon run --listen`).
    Listen(String),
    /// Connect to this endpoint (`platoon join --connect`).
    Connect(String),
}

impl Endpoints {
    /// The endpoint, e.g. `tcp/127.0.0.1:7447`.
    pub fn endpoint(&self) -> &str {
        match self {
            Endpoints::Listen(e) | Endpoints::Connect(e) => e,
        }
    }

    fn flag(&self) -> &'static str {
        match self {
            Endpoints::Listen(_) => "--listen",
            Endpoints::Connect(_) => "--connect",
        }
    }

    /// Checks the endpoint: `tcp/HOST:PORT`, or `tls/HOST:PORT` with `tls` given.
    pub fn check(&self, tls: Option<&TlsFiles>) -> Result<(), LinkError> {
        let bad = |why: String| LinkError::Input {
            flag: self.flag(),
            why,
        };
        let endpoint = self.endpoint();
        let (proto, address) = endpoint.split_once('/').ok_or_else(|| {
            bad(format!(
                "{endpoint:?}: expected tcp/HOST:PORT or tls/HOST:PORT"
            ))
        })?;
        match (proto, tls.is_some()) {
            ("tcp", false) | ("tls", true) => {}
            ("tcp", true) => {
                return Err(bad(format!(
                    "{endpoint:?}: TLS files given, so tls/HOST:PORT"
                )))
            }
            ("tls", false) => {
                return Err(bad(format!(
                    "{endpoint:?}: tls/ needs --tls-ca, --tls-cert and --tls-key"
                )))
            }
            _ => {
                return Err(bad(format!(
                    "{endpoint:?}: expected tcp/HOST:PORT or tls/HOST:PORT"
                )))
            }
        }
        let port = address.rsplit_once(':').map(|(_, p)| p);
        if port.and_then(|p| p.parse::<u16>().ok()).is_none() || address.contains(['#', '?', '"']) {
            return Err(bad(format!(
                "{endpoint:?}: expected HOST:PORT after {proto}/"
            )));
        }
        if let Some(tls) = tls {
            for (flag, path) in [
                ("--tls-ca", &tls.ca),
                ("--tls-cert", &tls.cert),
                ("--tls-key", &tls.key),
            ] {
                if !path.is_file() {
                    return Err(LinkError::Input {
                        flag,
                        why: format!("{}: no such file", path.display()),
                    });
                }
            }
        }
        Ok(())
    }

    /// The Zenoh session config of this side: peer mode, no multicast or gossip
    /// scouting, this endpoint only, TLS files when given.
    pub fn zenoh_config(&self, tls: Option<&TlsFiles>) -> Result<zenoh::Config, LinkError> {
        self.check(tls)?;
        let json = |v: &str| serde_json::to_string(v).unwrap_or_default();
        let endpoint = json(self.endpoint());
        // The joining side is a Zenoh client of the listening peer: one session, one
        // link, nothing it listens on.
        let (mode, listen, connect) = match self {
            Endpoints::Listen(_) => ("peer", format!("[{endpoint}]"), "[]".to_string()),
            Endpoints::Connect(_) => ("client", "[]".to_string(), format!("[{endpoint}]")),
        };
        let mut entries: Vec<(String, String)> = [
            ("mode", json(mode)),
            ("listen/endpoints", listen),
            ("connect/endpoints", connect),
            ("scouting/multicast/enabled", "false".into()),
            ("scouting/gossip/enabled", "false".into()),
        ]
        .map(|(k, v)| (k.to_string(), v))
        .into();
        if let Some(tls) = tls {
            let path = |p: &PathBuf| json(&p.display().to_string());
            let prefix = "transport/link/tls";
            entries.extend(
                [
                    ("root_ca_certificate", path(&tls.ca)),
                    ("listen_certificate", path(&tls.cert)),
                    ("listen_private_key", path(&tls.key)),
                    ("connect_certificate", path(&tls.cert)),
                    ("connect_private_key", path(&tls.key)),
                    ("enable_mtls", "true".into()),
                ]
                .map(|(k, v)| (format!("{prefix}/{k}"), v)),
            );
        }
        let mut config = zenoh::Config::default();
        for (key, value) in entries {
            config
                .insert_json5(&key, &value)
                .map_err(|e| LinkError::Setup(format!("zenoh config {key}: {e}")))?;
        }
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked_before_any_session() {
        assert!(Endpoints::Listen("tcp/127.0.0.1:7447".into())
            .check(None)
            .is_ok());
        for bad in [
            "127.0.0.1:7447",
            "udp/127.0.0.1:1",
            "tcp/127.0.0.1",
            "tcp/h:99999",
            "tls/h:1",
        ] {
            let e = Endpoints::Connect(bad.into()).check(None).unwrap_err();
            assert!(e.to_string().starts_with("--connect: "), "{e}");
        }
    }

    #[test]
    fn a_session_config_has_no_scouting_and_one_endpoint() {
        let config = Endpoints::Connect("tcp/127.0.0.1:7447".into())
            .zenoh_config(None)
            .unwrap();
        let text = format!("{config}");
        assert!(text.contains("127.0.0.1:7447"), "{text}");
        let listen = config.get_json("listen/endpoints").unwrap();
        assert!(!listen.contains("tcp"), "{listen}");
        assert_eq!(
            config.get_json("scouting/multicast/enabled").unwrap(),
            "false"
        );
        assert_eq!(config.get_json("scouting/gossip/enabled").unwrap(), "false");
    }
}
