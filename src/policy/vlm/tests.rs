//! The request a decision becomes, and what an answer means for it.

use base64::Engine;
use image::RgbImage;

use super::*;
use crate::agent::{Candidate, ImageSource, PoiKind};
use crate::scene::Category;

fn decision(task: Task, markers: &[u32], images: usize) -> Decision {
    let tags: Vec<String> = (1..=images).map(|k| format!("View {k}: <image>")).collect();
    Decision {
        task,
        goal: Category::Bed,
        step: 7,
        images: (0..images)
            .map(|k| RgbImage::from_pixel(8, 6, image::Rgb([40 * k as u8, 0, 0])))
            .collect(),
        sources: vec![ImageSource::Map; images],
        prompt: format!("Find a bed. {} Which one?", tags.join(" ")),
        candidates: markers
            .iter()
            .map(|&m| Candidate {
                marker: m,
                kind: PoiKind::Frontier,
                point: [m as f32, 0.0],
                floor_z: 0.0,
                stair_direction: 0,
            })
            .collect(),
        object_center: None,
        floor_z: 0.0,
        agent_point: [0.0, 0.0],
    }
}

fn config() -> VlmConfig {
    VlmConfig {
        endpoint: "http://127.0.0.1:9/v1/".into(),
        model: "qwen".into(),
        ..VlmConfig::default()
    }
}

#[test]
fn images_go_where_the_prompt_has_its_tags_in_order() {
    let d = decision(Task::FrontierSelect, &[1, 2], 3);
    let body = chat_body(&config(), &d).unwrap();
    assert_eq!(body["model"], "qwen");
    assert_eq!(body["max_tokens"], 1024);
    let content = body["messages"][0]["content"].as_array().unwrap();
    let kinds: Vec<&str> = content.iter().map(|p| p["type"].as_str().unwrap()).collect();
    assert_eq!(
        kinds,
        ["text", "image_url", "text", "image_url", "text", "image_url", "text"]
    );
    assert_eq!(content[0]["text"], "Find a bed. View 1: ");
    assert_eq!(content[6]["text"], " Which one?");
    // each image is the decision's own, in order: decode and compare a pixel
    for (k, part) in content.iter().filter(|p| p["type"] == "image_url").enumerate() {
        let url = part["image_url"]["url"].as_str().unwrap();
        let b64 = url.strip_prefix("data:image/png;base64,").expect("a PNG data URL");
        let bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
        let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(&img, &d.images[k], "image {k} is the decision's own, losslessly");
    }
    assert!(
        !content
            .iter()
            .any(|p| p["text"].as_str().is_some_and(|t| t.contains("<image>")))
    );
}

#[test]
fn the_url_takes_a_base_with_or_without_v1() {
    assert_eq!(config().url(), "http://127.0.0.1:9/v1/chat/completions");
    let plain = VlmConfig {
        endpoint: "http://h:8000".into(),
        ..config()
    };
    assert_eq!(plain.url(), "http://h:8000/v1/chat/completions");
}

#[test]
fn answers_mean_what_the_reward_engine_reads() {
    let cfg = RewardConfig::default();
    let read = |t: &str| read_answer(t, &cfg);
    let sel = decision(Task::FrontierSelect, &[1, 2, 3], 1);
    assert_eq!(
        choice_of(&sel, read("<think>x</think><answer>2</answer>")),
        Some(Choice::Select(2))
    );
    assert_eq!(
        choice_of(&sel, read("<answer>Marker 3.</answer>")),
        Some(Choice::Select(3))
    );
    assert_eq!(choice_of(&sel, read("<answer>0</answer>")), Some(Choice::Select(0)));
    // a marker that was not offered, two numbers, a word: no answer
    assert_eq!(choice_of(&sel, read("<answer>4</answer>")), None);
    assert_eq!(choice_of(&sel, read("<answer>1 or 2</answer>")), None);
    assert_eq!(choice_of(&sel, read("<answer>yes</answer>")), None);
    let confirm = decision(Task::ObjectConfirm, &[1], 1);
    assert_eq!(
        choice_of(&confirm, read("<answer>True</answer>")),
        Some(Choice::Confirm(Confirm::True))
    );
    assert_eq!(
        choice_of(&confirm, read("<answer>outdoor</answer>")),
        Some(Choice::Confirm(Confirm::Outdoor))
    );
    assert_eq!(choice_of(&confirm, read("<answer>1</answer>")), None);
    let ban = decision(Task::StagnationBan, &[1, 2], 2);
    assert_eq!(choice_of(&ban, read("<answer>1</answer>")), Some(Choice::YesNo(true)));
    assert_eq!(choice_of(&ban, read("<answer>no</answer>")), Some(Choice::YesNo(false)));
    assert_eq!(choice_of(&ban, read("<answer>-1</answer>")), None);
    let stair = decision(Task::StairType, &[1], 1);
    for way in crate::reward::StairWay::ALL {
        let text = format!("<think>the treads</think><answer>{way}</answer>");
        assert_eq!(choice_of(&stair, read(&text)), Some(Choice::Stair(way)));
    }
    assert_eq!(
        choice_of(&stair, read("<answer>Stair: Down.</answer>")),
        Some(Choice::Stair(crate::reward::StairWay::Down))
    );
    // numbers, yes/no and two words are no answer to a stair's type, and a
    // stair word none to another task
    for text in [
        "<answer>1</answer>",
        "<answer>yes</answer>",
        "<answer>up or down</answer>",
    ] {
        assert_eq!(choice_of(&stair, read(text)), None, "{text}");
    }
    assert_eq!(choice_of(&ban, read("<answer>up</answer>")), None);
    assert_eq!(choice_of(&confirm, read("<answer>none</answer>")), None);
    assert_eq!(choice_of(&sel, read("<answer>down</answer>")), None);
}

#[test]
fn a_decision_without_an_answer_gets_specs_fallback() {
    assert_eq!(fallback(Task::FrontierSelect), Choice::Select(0));
    assert_eq!(fallback(Task::StairSelect), Choice::Select(0));
    assert_eq!(fallback(Task::ObjectConfirm), Choice::Confirm(Confirm::Unconfirmed));
    assert_eq!(fallback(Task::FloorSwitch), Choice::YesNo(false));
    assert_eq!(fallback(Task::StagnationBan), Choice::YesNo(false));
    assert_eq!(fallback(Task::StairType), Choice::Select(0));
}

#[test]
fn completions_are_read_from_strings_parts_or_nothing() {
    let c = parse_completion(
        r#"{"choices":[{"message":{"role":"assistant","content":"<answer>1</answer>"}}],"usage":{"completion_tokens":5}}"#,
    )
    .unwrap();
    assert_eq!(c.text, "<answer>1</answer>");
    assert_eq!(c.completion_tokens, Some(5));
    let parts = parse_completion(
        r#"{"choices":[{"message":{"content":[{"type":"text","text":"a"},{"type":"text","text":"b"}]}}]}"#,
    )
    .unwrap();
    assert_eq!((parts.text.as_str(), parts.completion_tokens), ("ab", None));
    let empty = parse_completion(r#"{"choices":[{"message":{"content":null}}]}"#).unwrap();
    assert_eq!(empty.text, "");
    assert!(parse_completion("<html>").is_err());
    assert!(parse_completion(r#"{"choices":[]}"#).is_err());
}

#[test]
fn a_server_that_is_not_there_is_a_counted_unreadable_fallback_not_an_error() {
    let client = Arc::new(
        VlmClient::new(VlmConfig {
            retries: 1,
            backoff_ms: 1,
            timeout_s: 2.0,
            ..config()
        })
        .unwrap(),
    );
    let mut policy = VlmPolicy::new(client.clone());
    let reply = policy.decide(&decision(Task::FrontierSelect, &[1, 2], 1));
    assert_eq!(reply.choice, Choice::Select(0));
    assert!(reply.unreadable);
    let s = client.stats();
    assert_eq!((s.calls, s.failed, s.retries, s.unreadable), (1, 1, 1, 1));
}

#[test]
fn bad_settings_are_refused_by_name() {
    let err = |c: VlmConfig| VlmClient::new(c).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        err(VlmConfig {
            model: String::new(),
            ..config()
        })
        .contains("`model`")
    );
    assert!(
        err(VlmConfig {
            endpoint: "localhost:8000".into(),
            ..config()
        })
        .contains("`endpoint`")
    );
    assert!(
        err(VlmConfig {
            max_in_flight: 0,
            ..config()
        })
        .contains("`max_in_flight`")
    );
}

#[test]
fn stored_images_go_as_data_urls_of_their_own_type() {
    let png = [0x89, b'P', b'N', b'G', 13, 10, 26, 10];
    let jpeg = [0xff, 0xd8, 0xff, 0xe0];
    let body = chat_body_encoded(&config(), "A <image> and B <image>.", &[&png, &jpeg]).unwrap();
    let content = body["messages"][0]["content"].as_array().unwrap();
    let urls: Vec<&str> = content.iter().filter_map(|p| p["image_url"]["url"].as_str()).collect();
    assert!(urls[0].starts_with("data:image/png;base64,"));
    assert!(urls[1].starts_with("data:image/jpeg;base64,"));
    assert_eq!(content[0]["text"], "A ");
    let err = chat_body_encoded(&config(), "<image>", &[b"GIF89a"]).unwrap_err();
    assert!(err.to_string().contains("image 1"), "{err}");
}

#[test]
fn jpeg_when_configured_is_the_corpus_encoders_jpeg() {
    let d = decision(Task::FrontierSelect, &[1, 2], 2);
    let config = VlmConfig {
        image_encoding: crate::codec::ImageEncoding::Jpeg,
        jpeg_quality: 85,
        ..config()
    };
    let body = chat_body(&config, &d).unwrap();
    let content = body["messages"][0]["content"].as_array().unwrap();
    let urls: Vec<&str> = content.iter().filter_map(|p| p["image_url"]["url"].as_str()).collect();
    assert_eq!(urls.len(), 2);
    for (k, url) in urls.iter().enumerate() {
        let b64 = url.strip_prefix("data:image/jpeg;base64,").expect("a JPEG data URL");
        let bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
        // byte for byte what a JPEG corpus at quality 85 stores for this view
        assert_eq!(bytes, crate::codec::jpeg(&d.images[k], 85).unwrap(), "image {k}");
    }
}

#[test]
fn logprobs_are_asked_for_by_default_and_not_when_off() {
    let d = decision(Task::FrontierSelect, &[1, 2], 1);
    let body = chat_body(&config(), &d).unwrap();
    assert_eq!(
        (body["logprobs"].clone(), body["top_logprobs"].clone()),
        (true.into(), 5.into())
    );
    let off = VlmConfig {
        logprobs: false,
        ..config()
    };
    let body = chat_body(&off, &d).unwrap();
    assert!(
        body.get("logprobs").is_none() && body.get("top_logprobs").is_none(),
        "{body}"
    );
    let stored = chat_body_encoded(&config(), "<image>", &[&[0xff, 0xd8, 0xff, 0xe0]]).unwrap();
    assert_eq!(stored["top_logprobs"], 5);
    // out of range: refused by name, unless logprobs are off
    let err = |c: VlmConfig| VlmClient::new(c).err().map(|e| e.to_string()).unwrap_or_default();
    for k in [0, 21] {
        let e = err(VlmConfig {
            top_logprobs: k,
            ..config()
        });
        assert!(e.contains("`top_logprobs`"), "{e}");
    }
    assert!(
        VlmClient::new(VlmConfig {
            logprobs: false,
            top_logprobs: 0,
            ..config()
        })
        .is_ok()
    );
}

#[test]
fn a_completion_with_logprobs_carries_its_entropy_and_one_without_none() {
    // token 1: 0.5 and 0.25 (0.25 left over) = 1.5 ln 2; token 2: certain = 0
    let body = format!(
        r#"{{"choices":[{{"message":{{"content":"<answer>1</answer>"}},
            "logprobs":{{"content":[
              {{"token":"<","logprob":{a},"top_logprobs":[{{"token":"<","logprob":{a}}},{{"token":"x","logprob":{b}}}]}},
              {{"token":"1","logprob":0.0,"top_logprobs":[{{"token":"1","logprob":0.0}}]}}]}}}}]}}"#,
        a = 0.5f64.ln(),
        b = 0.25f64.ln()
    );
    let c = parse_completion(&body).unwrap();
    let e = c.entropy.unwrap();
    assert_eq!(e.tokens, 2);
    assert!((e.sum - 1.5 * 2f64.ln()).abs() < 1e-12, "{e:?}");
    // no logprobs, or logprobs that are not numbers: an answer all the same
    let plain = parse_completion(r#"{"choices":[{"message":{"content":"<answer>1</answer>"}}]}"#).unwrap();
    assert_eq!(plain.entropy, None);
    let odd = parse_completion(
        r#"{"choices":[{"message":{"content":"a"},"logprobs":{"content":[{"top_logprobs":"many"}]}}]}"#,
    )
    .unwrap();
    assert_eq!((odd.text.as_str(), odd.entropy), ("a", None));
}

/// A CA made for one test, and a server certificate for 127.0.0.1 it signed.
struct TestPki {
    ca_pem: String,
    server_cert: tokio_rustls::rustls::pki_types::CertificateDer<'static>,
    server_key: Vec<u8>,
}

impl TestPki {
    fn new(ca_name: &str) -> TestPki {
        use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair, KeyUsagePurpose};
        let ca_key = KeyPair::generate().unwrap();
        let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
        ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        ca.distinguished_name.push(DnType::CommonName, ca_name);
        ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        let ca_pem = ca.self_signed(&ca_key).unwrap().pem();
        let issuer = Issuer::new(ca, ca_key);
        let server_key = KeyPair::generate().unwrap();
        // an IP address SAN, so the client checks the name it dialled
        let server = CertificateParams::new(vec!["127.0.0.1".to_string()]).unwrap();
        let server_cert = server.signed_by(&server_key, &issuer).unwrap();
        TestPki {
            ca_pem,
            server_cert: server_cert.der().clone(),
            server_key: server_key.serialize_der(),
        }
    }
}

/// An OpenAI chat-completions server over HTTPS on a loopback port: every
/// POST gets one completion naming the model the request asked for (so the
/// body is seen to cross the TLS connection), every GET a model list.
/// Handshakes the client aborts are counted.
struct TlsServer {
    url: String,
    failed_handshakes: Arc<std::sync::atomic::AtomicUsize>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl TlsServer {
    fn start(pki: &TestPki) -> TlsServer {
        use http_body_util::{BodyExt, Full};
        use tokio_rustls::rustls;

        let key = rustls::pki_types::PrivatePkcs8KeyDer::from(pki.server_key.clone());
        // ring, named, as the client's: rustls marks it deprecated for its
        // lack of post-quantum key exchange, which a loopback test does not need
        #[allow(deprecated)]
        let tls = rustls::ServerConfig::builder_with_provider(Arc::new(rustls::crypto::ring::default_provider()))
            .with_safe_default_protocol_versions()
            .unwrap()
            .with_no_client_auth()
            .with_single_cert(vec![pki.server_cert.clone()], key.into())
            .unwrap();
        let acceptor = tokio_rustls::TlsAcceptor::from(Arc::new(tls));
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let listener = runtime.block_on(tokio::net::TcpListener::bind("127.0.0.1:0")).unwrap();
        let url = format!("https://{}", listener.local_addr().unwrap());
        let failed_handshakes = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let failed = failed_handshakes.clone();
        let (tx, mut rx) = tokio::sync::oneshot::channel::<()>();
        let serve = async move {
            loop {
                let (tcp, _) = tokio::select! {
                    accepted = listener.accept() => accepted.unwrap(),
                    _ = &mut rx => return,
                };
                let (acceptor, failed) = (acceptor.clone(), failed.clone());
                tokio::spawn(async move {
                    let Ok(stream) = acceptor.accept(tcp).await else {
                        failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        return;
                    };
                    let service = hyper::service::service_fn(
                        |request: hyper::Request<hyper::body::Incoming>| async move {
                            let post = request.method() == hyper::Method::POST;
                            let body = request.into_body().collect().await?.to_bytes();
                            let answer = if post {
                                let asked: serde_json::Value = serde_json::from_slice(&body).unwrap_or_default();
                                serde_json::json!({
                                    "object": "chat.completion",
                                    "choices": [{"index": 0, "finish_reason": "stop", "message": {
                                        "role": "assistant",
                                        "content": format!("<answer>2</answer> from {}", asked["model"].as_str().unwrap_or("?")),
                                    }}],
                                    "usage": {"prompt_tokens": 9, "completion_tokens": 4, "total_tokens": 13},
                                })
                            } else {
                                serde_json::json!({"object": "list", "data": [{"id": "qwen"}]})
                            };
                            let mut response = hyper::Response::new(Full::new(bytes_of(&answer)));
                            response.headers_mut().insert(
                                hyper::header::CONTENT_TYPE,
                                hyper::header::HeaderValue::from_static("application/json"),
                            );
                            Ok::<_, hyper::Error>(response)
                        },
                    );
                    let io = hyper_util::rt::TokioIo::new(stream);
                    let _ = hyper::server::conn::http1::Builder::new()
                        .serve_connection(io, service)
                        .await;
                });
            }
        };
        let thread = std::thread::spawn(move || runtime.block_on(serve));
        TlsServer {
            url,
            failed_handshakes,
            shutdown: Some(tx),
            thread: Some(thread),
        }
    }
}

fn bytes_of(v: &serde_json::Value) -> hyper::body::Bytes {
    hyper::body::Bytes::from(serde_json::to_vec(v).unwrap())
}

impl Drop for TlsServer {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn tls_config(server: &TlsServer, ca_file: Option<std::path::PathBuf>) -> VlmConfig {
    VlmConfig {
        endpoint: server.url.clone(),
        retries: 0,
        timeout_s: 10.0,
        ca_file,
        ..config()
    }
}

#[test]
fn an_https_endpoint_answers_when_its_ca_is_given() {
    let pki = TestPki::new("pigeon test CA");
    let server = TlsServer::start(&pki);
    let dir = tempfile::tempdir().unwrap();
    // a bundle: an unrelated CA first, so every certificate of the file
    // must be trusted, not only the first
    let other = TestPki::new("another CA");
    let ca_file = dir.path().join("bundle.pem");
    std::fs::write(&ca_file, format!("{}{}", other.ca_pem, pki.ca_pem)).unwrap();
    let client = VlmClient::new(tls_config(&server, Some(ca_file))).unwrap();
    let body = chat_body(client.config(), &decision(Task::FrontierSelect, &[1, 2], 1)).unwrap();
    let c = client.complete(&body).unwrap();
    assert_eq!(c.text, "<answer>2</answer> from qwen");
    assert_eq!((c.completion_tokens, c.attempts), (Some(4), 1));
    assert_eq!(client.served_models().unwrap(), Some(vec!["qwen".to_string()]));
    // and the policy reads it as over plain http
    let mut policy = VlmPolicy::new(Arc::new(client));
    let reply = policy.decide(&decision(Task::FrontierSelect, &[1, 2], 1));
    assert_eq!((reply.choice, reply.unreadable), (Choice::Select(2), false));
    assert_eq!(server.failed_handshakes.load(std::sync::atomic::Ordering::Relaxed), 0);
}

#[test]
fn an_https_endpoint_of_an_unknown_ca_is_a_transport_error_naming_the_certificate() {
    let pki = TestPki::new("pigeon test CA");
    let server = TlsServer::start(&pki);
    // only the public roots: the test CA is not among them
    let client = VlmClient::new(VlmConfig {
        retries: 3,
        backoff_ms: 1,
        ..tls_config(&server, None)
    })
    .unwrap();
    let e = client.complete(&serde_json::json!({"model": "qwen"})).unwrap_err();
    let VlmError::Transport { cause, attempts, .. } = &e else {
        panic!("not a transport error: {e}");
    };
    assert!(
        cause.contains("certificate") && cause.contains("UnknownIssuer"),
        "{cause}"
    );
    assert!(cause.contains("`ca_file`"), "the message says what to give: {cause}");
    assert!(e.to_string().contains(&server.url), "{e}");
    // not retried: waiting does not make a certificate trusted
    let s = client.stats();
    assert_eq!((*attempts, s.retries, s.failed), (1, 0, 1));
    // a CA file with another CA in it does not vouch for this server either
    let dir = tempfile::tempdir().unwrap();
    let ca_file = dir.path().join("other.pem");
    std::fs::write(&ca_file, TestPki::new("another CA").ca_pem).unwrap();
    let client = VlmClient::new(tls_config(&server, Some(ca_file))).unwrap();
    let e = client.served_models().unwrap_err();
    assert!(e.to_string().contains("UnknownIssuer"), "{e}");
    // the server saw both handshakes end without a connection (it learns of
    // the client's alert a moment after the client gave up: wait for it)
    let since = std::time::Instant::now();
    while server.failed_handshakes.load(std::sync::atomic::Ordering::Relaxed) < 2 {
        assert!(
            since.elapsed() < std::time::Duration::from_secs(5),
            "the server saw no failed handshake"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn a_ca_file_that_is_missing_or_holds_no_certificate_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let err = |path: &std::path::Path| {
        let config = VlmConfig {
            endpoint: "https://127.0.0.1:9".into(),
            ca_file: Some(path.to_path_buf()),
            ..config()
        };
        VlmClient::new(config).err().map(|e| e.to_string()).unwrap_or_default()
    };
    let missing = dir.path().join("missing.pem");
    let e = err(&missing);
    assert!(
        e.contains("`ca_file`") && e.contains(&missing.display().to_string()) && e.contains("cannot read"),
        "{e}"
    );
    // a key, or text, is no certificate
    let key = dir.path().join("key.pem");
    std::fs::write(&key, rcgen::KeyPair::generate().unwrap().serialize_pem()).unwrap();
    let text = dir.path().join("notes.pem");
    std::fs::write(&text, "not a certificate\n").unwrap();
    for path in [&key, &text] {
        let e = err(path);
        assert!(
            e.contains("`ca_file`") && e.contains(&path.display().to_string()) && e.contains("no PEM certificate"),
            "{e}"
        );
    }
    // a certificate block whose bytes are no certificate
    let garbage = dir.path().join("garbage.pem");
    std::fs::write(
        &garbage,
        "-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n",
    )
    .unwrap();
    let e = err(&garbage);
    assert!(
        e.contains("`ca_file`") && e.contains(&garbage.display().to_string()),
        "{e}"
    );
}

#[test]
fn a_relative_ca_file_is_taken_from_the_config_files_folder() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("vlm.toml");
    std::fs::write(
        &path,
        "[vlm]\nendpoint = \"https://h:8443\"\nmodel = \"m\"\nca_file = \"certs/ca.pem\"\n",
    )
    .unwrap();
    let c = VlmConfig::from_toml_file(&path).unwrap();
    assert_eq!(c.ca_file, Some(dir.path().join("certs/ca.pem")));
    c.validate().unwrap();
    let absolute = VlmConfig {
        ca_file: Some("/etc/ca.pem".into()),
        ..config()
    };
    let mut moved = absolute.clone();
    moved.paths_relative_to(&path);
    assert_eq!(moved, absolute);
}
