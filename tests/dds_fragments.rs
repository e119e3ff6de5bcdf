//! Samples over one UDP datagram between RustDDS endpoints: this test process is a ros2-client
//! (RustDDS) client of `rigsim sim`'s parameter services, so it opens DDS sockets itself and
//! runs only inside a private network namespace (`scripts/netns cargo test --test
//! dds_fragments`). The stock peers' side of the same replies is in tests/ros2_jazzy.rs and
//! tests/python_peers.rs.

mod common;
use common::rigsim;
use ros2_client::qos::History;
use ros2_client::rcl_interfaces::{GetParametersRequest, GetParametersResponse};
use ros2_client::{
    Client, Context, Name, NodeName, NodeOptions, QosProfile, ServiceMapping, ServiceTypeName,
};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The number of values in the reply to one `get_parameters` request for `names`, or None if
/// no reply came within `wait`.
fn get(
    client: &Client<GetParametersRequest, GetParametersResponse>,
    names: Vec<String>,
    wait: Duration,
) -> Option<usize> {
    let id = client
        .send_request(GetParametersRequest { names })
        .unwrap_or_else(|e| panic!("send_request: {e:?}"));
    let end = Instant::now() + wait;
    while Instant::now() < end {
        match client.receive_response() {
            Ok(Some((rid, reply))) if rid == id => return Some(reply.values.len()),
            // a reply to an earlier try, or to no request of ours
            Ok(_) | Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    None
}

/// `get_parameters` replies of 65 KB (1362 names, no longer one datagram with the reply's related
/// sample identity as inline QoS) and 96 KB (2000 names), both DATA_FRAG fragments with it,
/// reach a RustDDS client, and so does the next reply after each.
#[test]
fn a_rustdds_client_gets_replies_over_one_datagram_and_the_next() {
    common::require_private_network();
    let mut sim = rigsim()
        .args(["sim", "--seconds", "30"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let ctx = Context::new().unwrap_or_else(|e| panic!("{e:?}"));
    let mut node = ctx
        .new_node(
            NodeName::new("/", "fragments_client").unwrap_or_else(|e| panic!("{e:?}")),
            NodeOptions::new(),
        )
        .unwrap_or_else(|e| panic!("{e:?}"));
    // the QoS of ros2-client's parameter services (reliable, keep last 1)
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
    let client = node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/rig/rigsim_sim", "get_parameters").unwrap_or_else(|e| panic!("{e:?}")),
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            qos.clone(),
            qos,
        )
        .unwrap_or_else(|e| panic!("{e:?}"));
    let small = || vec!["fault.kind".to_string()];
    // the first reply once discovery has matched both ways
    let t0 = Instant::now();
    let mut first = None;
    while first.is_none() && t0.elapsed() < Duration::from_secs(15) {
        first = get(&client, small(), Duration::from_secs(1));
    }
    let mut got = vec![first];
    for n in [1362, 2000] {
        let names: Vec<String> = (0..n).map(|i| format!("p{i:05}")).collect();
        got.push(get(&client, names, Duration::from_secs(6)));
        got.push(get(&client, small(), Duration::from_secs(6)));
    }
    let _ = sim.kill();
    let _ = sim.wait();
    assert_eq!(
        got,
        [Some(1), Some(1362), Some(1), Some(2000), Some(1)],
        "replies: small, 1362 names, small, 2000 names, small"
    );
}
