//! The LLM client against an https server on loopback with a self-signed certificate: trusted
//! through `SSL_CERT_FILE` (or the config's roots) it gets a valid plan; untrusted, the TLS
//! handshake fails and the template answers with a visible warning. `OPENAI_BASE_URL` alone
//! points `rgvlmd reason plan` at the server.

mod common;

use engine::acts::TeachingAct;
use engine::reasoning::{LlmConfig, LlmReasoner, PlanSource, Reasoner, Request};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::Arc;
use std::time::Duration;

const ANSWER: &str = r#"{"speech": "Yes, three quarters is right! Now try five eighths.",
  "segments": [{"act": "praise", "text": "Yes, three quarters is right!"},
               {"act": "challenge", "text": "Now try five eighths."}]}"#;

/// Answers one chat-completions request on `stream` with [`ANSWER`].
fn answer(stream: &mut impl ReadWrite) {
    let mut length = 0usize;
    let body = {
        let mut reader = BufReader::new(&mut *stream);
        let mut line = String::new();
        if reader.read_line(&mut line).is_err() || !line.starts_with("POST /v1/chat/completions ") {
            return;
        }
        loop {
            let mut header = String::new();
            if reader.read_line(&mut header).is_err() || header == "\r\n" || header.is_empty() {
                break;
            }
            if let Some(v) = header.to_ascii_lowercase().strip_prefix("content-length:") {
                length = v.trim().parse().unwrap_or(0);
            }
        }
        let mut body = vec![0; length];
        if reader.read_exact(&mut body).is_err() {
            return;
        }
        body
    };
    let request: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert!(request["messages"].is_array());
    let reply = serde_json::json!({
        "id": "tls", "object": "chat.completion",
        "choices": [{"index": 0, "finish_reason": "stop",
                     "message": {"role": "assistant", "content": ANSWER}}]
    })
    .to_string();
    let _ = write!(
        stream,
        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{reply}",
        reply.len()
    );
    let _ = stream.flush();
}

trait ReadWrite: Read + Write {}
impl<T: Read + Write> ReadWrite for T {}

/// An https server on 127.0.0.1 with a fresh self-signed certificate for that address:
/// its base URL and the certificate as PEM.
fn serve_tls() -> (String, String) {
    serve_tls_with(false)
}

/// As [`serve_tls`]; with `ca`, the certificate says it is a CA's (basicConstraints CA:TRUE),
/// as `openssl req -x509` makes one by default.
fn serve_tls_with(ca: bool) -> (String, String) {
    let mut params = rcgen::CertificateParams::new(vec!["127.0.0.1".to_string()]).unwrap();
    if ca {
        params.is_ca = rcgen::IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
    }
    let signing_key = rcgen::KeyPair::generate().unwrap();
    let cert = params.self_signed(&signing_key).unwrap();
    let pem = cert.pem();
    let chain = vec![cert.der().clone()];
    let key = rustls::pki_types::PrivateKeyDer::Pkcs8(signing_key.serialize_der().into());
    let config = Arc::new(
        rustls::ServerConfig::builder_with_provider(Arc::new(
            rustls::crypto::aws_lc_rs::default_provider(),
        ))
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_no_client_auth()
        .with_single_cert(chain, key)
        .unwrap(),
    );
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("https://{}/v1", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        for tcp in listener.incoming().flatten() {
            let config = config.clone();
            std::thread::spawn(move || {
                let connection = rustls::ServerConnection::new(config).unwrap();
                let mut tls = rustls::StreamOwned::new(connection, tcp);
                answer(&mut tls);
                tls.conn.send_close_notify();
                let _ = tls.flush();
            });
        }
    });
    (url, pem)
}

fn request() -> Request {
    Request {
        act: TeachingAct::Praise,
        learner_text: "Is it 3/4?".into(),
        topic: "fractions".into(),
        valence: 0.5,
        arousal: 0.4,
    }
}

#[test]
fn a_trusted_self_signed_server_gives_the_plan_and_an_untrusted_one_does_not() {
    let (url, pem) = serve_tls();
    let mut config = LlmConfig::new(&url);
    config.timeout = Duration::from_secs(10);
    config.retries = 0;
    let mut untrusted = LlmReasoner::new(config.clone(), 1);
    assert_eq!(config.trust_pem(pem.as_bytes(), "test.pem"), Ok(1));
    let mut trusted = LlmReasoner::new(config, 1);

    let plan = trusted.plan(&request());
    assert!(
        matches!(plan.source, PlanSource::Llm { attempt: 1, .. }),
        "{:?}",
        plan.source
    );
    assert_eq!(plan.segments.len(), 2);

    let fallback = untrusted.plan(&request());
    let notice = fallback.source.fallback_notice().expect("a fallback");
    assert!(notice.contains("template reasoner answered"), "{notice}");
}

#[test]
fn openai_base_url_alone_points_reason_plan_at_the_server() {
    let (url, pem) = serve_tls();
    let dir = tempfile::tempdir().unwrap();
    let cert = dir.path().join("server.pem");
    std::fs::write(&cert, &pem).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(["reason", "plan", "--act", "praise", "--text", "Is it 3/4?"])
        .env("OPENAI_BASE_URL", &url)
        .env("SSL_CERT_FILE", &cert)
        .env_remove("RGVLMD_LLM_KEY")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let plan: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(plan["source"]["kind"], "llm", "{stdout}");
    assert!(!stderr.contains("warning"), "{stderr}");

    // Without the certificate the handshake fails, and the fallback says so in one line.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(["reason", "plan", "--act", "praise", "--text", "Is it 3/4?"])
        .args(["--retries", "0"])
        .env("OPENAI_BASE_URL", &url)
        .env_remove("SSL_CERT_FILE")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(
        stderr
            .lines()
            .filter(|l| l.starts_with("warning: the LLM server gave no valid plan"))
            .count(),
        1,
        "{stderr}"
    );
}

#[test]
fn a_refused_certificate_is_named_in_plain_words_and_not_retried() {
    use engine::reasoning::llm::FailureKind;
    let failures = |url: &str, pem: Option<&str>| {
        let mut config = LlmConfig::new(url);
        config.timeout = Duration::from_secs(10);
        config.retries = 2;
        if let Some(pem) = pem {
            config.trust_pem(pem.as_bytes(), "server.pem").unwrap();
        }
        let mut reasoner = LlmReasoner::new(config, 1);
        let plan = reasoner.plan(&request());
        assert!(matches!(plan.source, PlanSource::Fallback { .. }));
        reasoner
            .last_attempts
            .iter()
            .map(|a| a.failure.clone().expect("a failed attempt"))
            .collect::<Vec<_>>()
    };
    let (url, _) = serve_tls();
    let untrusted = failures(&url, None);
    assert_eq!(
        untrusted.len(),
        1,
        "no retry of a refused certificate: {untrusted:?}"
    );
    assert_eq!(untrusted[0].kind, FailureKind::Certificate);
    assert!(
        untrusted[0].message.contains("does not trust")
            && untrusted[0].message.contains("SSL_CERT_FILE"),
        "{}",
        untrusted[0].message
    );
    let (url, pem) = serve_tls_with(true);
    let ca = failures(&url, Some(&pem));
    assert_eq!(ca.len(), 1, "{ca:?}");
    assert_eq!(ca[0].kind, FailureKind::Certificate);
    assert!(
        ca[0].message.contains("CA certificate")
            && ca[0].message.contains("basicConstraints=critical,CA:FALSE"),
        "{}",
        ca[0].message
    );
}
