//! `servocell run --live`: a client of the Foxglove WebSocket protocol
//! (`foxglove.sdk.v1`) on the loopback sees `run.mcap`'s channels advertised,
//! subscribes and receives the run's messages while the run converges; an address in
//! use is refused (exit 2, the address named).

mod common;

use std::collections::BTreeMap;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::protobuf::Descriptors;
use serde_json::Value;
use servocell::record::mcap_recorder::topics;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("servocell-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A port free on the loopback a moment ago.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Connect with the Foxglove subprotocol, retrying while the server starts (bounded:
/// a server that never comes fails the test instead of hanging it).
fn connect(port: u16) -> WebSocket<TcpStream> {
    for _ in 0..600 {
        if let Ok(stream) = TcpStream::connect(("127.0.0.1", port)) {
            stream
                .set_read_timeout(Some(Duration::from_secs(60)))
                .unwrap();
            let mut request = format!("ws://127.0.0.1:{port}")
                .into_client_request()
                .unwrap();
            request
                .headers_mut()
                .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
            let (ws, response) = tungstenite::client(request, stream).unwrap();
            assert_eq!(
                response.headers()["Sec-WebSocket-Protocol"],
                "foxglove.sdk.v1"
            );
            return ws;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("nothing listens on 127.0.0.1:{port}");
}

#[test]
fn a_client_on_the_loopback_receives_the_mcap_channels_while_the_run_converges() {
    let port = free_port();
    let out = out_dir("stream");
    let mut child = Command::new(env!("CARGO_BIN_EXE_servocell"))
        .arg("run")
        .arg(scenario("sim1_planar.toml"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plots",
            "--live",
            &format!("127.0.0.1:{port}"),
            "--live-fast",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut ws = connect(port);

    // serverInfo, then the channels advertised (in one or more messages).
    let mut server_info = None;
    let mut channels: BTreeMap<String, (u64, String)> = BTreeMap::new();
    let mut descriptors: BTreeMap<u64, (String, Descriptors)> = BTreeMap::new();
    let expected = [
        topics::IMAGE,
        topics::CALIBRATION,
        topics::ANNOTATIONS,
        topics::PLAN_ANNOTATIONS,
        topics::TF,
        topics::PLANNED_PATH,
        topics::ACTUAL_PATH,
        topics::SCENE,
        topics::IMAGE_ERROR,
        topics::TWIST,
        topics::DEPTH,
        topics::PLANNER,
    ];
    while channels.len() < expected.len() {
        let Message::Text(text) = ws.read().unwrap() else {
            continue;
        };
        let v: Value = serde_json::from_str(&text).unwrap();
        match v["op"].as_str().unwrap() {
            "serverInfo" => server_info = Some(v),
            "advertise" => {
                for c in v["channels"].as_array().unwrap() {
                    channels.insert(
                        c["topic"].as_str().unwrap().to_owned(),
                        (
                            c["id"].as_u64().unwrap(),
                            c["schemaName"].as_str().unwrap().to_owned(),
                        ),
                    );
                    let name = c["schemaName"].as_str().unwrap();
                    let text = c["schema"].as_str().unwrap();
                    if name.starts_with("foxglove.") {
                        // The SDK's protobuf messages, the schema a base64
                        // FileDescriptorSet (as in run.mcap by default).
                        assert_eq!(c["encoding"], "protobuf", "{c}");
                        assert_eq!(c["schemaEncoding"], "protobuf", "{c}");
                        let data = servocell::foxglove::base64_decode(text).unwrap();
                        let d = Descriptors::parse(&data).unwrap();
                        assert!(d.get(name).is_some(), "{name} in its descriptor");
                        descriptors.insert(c["id"].as_u64().unwrap(), (name.to_owned(), d));
                    } else {
                        assert_eq!(c["encoding"], "json", "{c}");
                        assert_eq!(c["schemaEncoding"], "jsonschema", "{c}");
                        let schema: Value = serde_json::from_str(text)
                            .unwrap_or_else(|e| panic!("{}: schema is not JSON: {e}", c["topic"]));
                        assert!(schema.is_object(), "{c}");
                    }
                }
            }
            _ => {}
        }
    }
    let info = server_info.expect("serverInfo before advertise");
    assert!(
        info["name"].as_str().unwrap().starts_with("servocell"),
        "{info}"
    );
    let mut advertised: Vec<&str> = channels.keys().map(String::as_str).collect();
    advertised.sort_unstable();
    let mut want = expected.to_vec();
    want.sort_unstable();
    assert_eq!(advertised, want, "a free camera's channels, as in run.mcap");
    assert_eq!(channels[topics::IMAGE].1, "foxglove.CompressedImage");
    assert_eq!(channels[topics::TF].1, "foxglove.FrameTransform");
    assert_eq!(channels[topics::IMAGE_ERROR].1, "servocell.ImageError");

    // Subscribe to the image error (one message per step) and the camera image.
    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [
            {"id": 1, "channelId": channels[topics::IMAGE_ERROR].0},
            {"id": 2, "channelId": channels[topics::IMAGE].0},
        ],
    });
    ws.send(Message::text(subscribe.to_string())).unwrap();

    // Binary message data: op 0x01, subscription id (u32 LE), log time (u64 LE, ns),
    // the JSON message.
    let mut errors = Vec::new();
    let mut images = 0;
    loop {
        let data = match ws.read() {
            Ok(Message::Binary(data)) => data,
            Ok(Message::Close(_)) | Err(_) => break,
            Ok(_) => continue,
        };
        assert_eq!(data[0], 1, "message data");
        let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
        let log_ns = u64::from_le_bytes(data[5..13].try_into().unwrap());
        let msg: Value = match sub {
            2 => {
                let (name, d) = &descriptors[&channels[topics::IMAGE].0];
                d.to_json(name, &data[13..]).unwrap()
            }
            _ => serde_json::from_slice(&data[13..]).unwrap(),
        };
        let stamp = msg["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
            + msg["timestamp"]["nsec"].as_u64().unwrap();
        assert_eq!(stamp, log_ns, "log time = the message's simulated time");
        match sub {
            1 => errors.push((log_ns, msg["rms_px"].as_f64().unwrap())),
            2 => {
                assert_eq!(msg["format"], "png");
                assert!(!msg["data"].as_str().unwrap().is_empty());
                images += 1;
            }
            other => panic!("a message of subscription {other}"),
        }
    }
    let status = child.wait().unwrap();
    let stdout = String::from_utf8_lossy(&child.stdout.take().map_or_else(Vec::new, |mut s| {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut s, &mut b).unwrap();
        b
    }))
    .into_owned();
    assert!(status.success(), "{status}: {stdout}");
    assert!(
        stdout.contains(&format!("ws://127.0.0.1:{port}")),
        "{stdout}"
    );
    assert!(!errors.is_empty(), "no /servo/image_error message received");
    assert!(images > 0, "no /camera/image message received");
    assert!(
        errors.windows(2).all(|w| w[0].0 < w[1].0),
        "messages in simulated time order"
    );

    // The run converged and its files were finalized as without --live.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "converged", "{summary}");
    let mcap = std::fs::read(out.join("run.mcap")).unwrap();
    assert!(mcap.ends_with(b"\x89MCAP0\r\n"), "run.mcap finalized");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_address_in_use_is_refused_naming_it() {
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let out = out_dir("in-use");
    let o = Command::new(env!("CARGO_BIN_EXE_servocell"))
        .arg("run")
        .arg(scenario("sim1_planar.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--live", &format!("127.0.0.1:{port}")])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&format!("127.0.0.1:{port}")), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !out.join("summary.json").exists(),
        "no run without its server"
    );
    drop(taken);
}

#[test]
fn an_address_that_is_not_ip_and_port_is_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_servocell"))
        .arg("run")
        .arg(scenario("sim1_planar.toml"))
        .args(["--live", "localhost"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("localhost"), "{stderr}");
}
