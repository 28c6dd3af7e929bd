//! A WebSocket client on 127.0.0.1 subscribes to every channel the live server advertises and
//! receives at least one message on each (Foxglove's protocol: advertise, subscribe, binary
//! message data with opcode 1), while a file-less logger feeds it tick records.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use mcap_log::{Logger, LoggerSettings};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, http::HeaderValue};
use viz::{LiveSettings, LiveTap, TickEncoder};

#[test]
fn a_client_receives_every_channel() {
    let tap = LiveTap::start(LiveSettings { port: 0, rate_hz: 200.0, ..LiveSettings::default() }, None).expect("server");
    let port = tap.port();
    assert_ne!(port, 0);
    let logger =
        Logger::with_encoder(None, LoggerSettings::default(), Some(Box::new(tap)), TickEncoder::new().expect("encoder")).expect("logger");

    let mut request = format!("ws://127.0.0.1:{port}").into_client_request().expect("request");
    request.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
    let stream = std::net::TcpStream::connect(("127.0.0.1", port)).expect("connect");
    stream.set_read_timeout(Some(Duration::from_millis(50))).expect("timeout");
    let (mut ws, _) = tungstenite::client(request, stream).expect("handshake");

    let records = common::records(200);
    let mut channels: BTreeMap<u64, String> = BTreeMap::new(); // channel id → topic
    let mut subscribed: BTreeMap<u32, String> = BTreeMap::new(); // subscription id → topic
    let mut got: BTreeSet<String> = BTreeSet::new();
    let start = Instant::now();
    let mut k = 0usize;
    while got.len() < 4 && start.elapsed() < Duration::from_secs(20) {
        // Keep the log going (the URDF is latched: re-sent every second).
        let r = &records[k % records.len()];
        logger.log(k as u64 * 1_000_000, r);
        k += 1;
        std::thread::sleep(Duration::from_millis(1));
        match ws.read() {
            Ok(Message::Text(text)) => {
                let v: serde_json::Value = serde_json::from_str(text.as_str()).expect("json");
                if v["op"] == "advertise" {
                    let mut subs = Vec::new();
                    for c in v["channels"].as_array().expect("channels") {
                        let id = c["id"].as_u64().expect("id");
                        let topic = c["topic"].as_str().expect("topic").to_string();
                        let sub = subscribed.len() as u32 + 1;
                        subscribed.insert(sub, topic.clone());
                        channels.insert(id, topic);
                        subs.push(serde_json::json!({"id": sub, "channelId": id}));
                    }
                    let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(Message::text(msg.to_string())).expect("subscribe");
                }
            }
            Ok(Message::Binary(b)) => {
                assert!(b.len() >= 13, "message data: opcode, subscription id, timestamp, payload");
                if b[0] == 1 {
                    let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                    if let Some(topic) = subscribed.get(&sub) {
                        got.insert(topic.clone());
                    }
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) => panic!("websocket: {e}"),
        }
    }
    let want: BTreeSet<String> =
        ["/controller/tick", "/tf", "/controller/scene", "/robot_description"].iter().map(|s| s.to_string()).collect();
    assert_eq!(channels.values().cloned().collect::<BTreeSet<_>>(), want, "advertised channels");
    assert_eq!(got, want, "a message on every channel");
    let _ = ws.close(None);
    logger.finish().expect("finish");
}
