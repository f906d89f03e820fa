//! One writer per service: a second publisher, notifier or board is refused,
//! a service created by someone else with room for more writers is refused,
//! a board an ended run's reader still holds is claimed once it lets go, and a
//! private root must really be private.

use iceoryx2::prelude::*;
use std::os::unix::fs::PermissionsExt;
use tunnel_ipc::*;

fn unique_prefix(test: &str) -> String {
    format!("writers/{}/{test}", std::process::id())
}

#[test]
fn a_second_publisher_of_an_input_is_refused() {
    let bus = Bus::<ipc::Service>::open("plant", &unique_prefix("second-pub")).unwrap();
    let intruder = Bus::<ipc::Service>::open("intruder", bus.prefix()).unwrap();
    let scan = bus.publisher(&SCAN_TOP_TOPIC).unwrap();
    let Err(err) = intruder.publisher(&SCAN_TOP_TOPIC) else {
        panic!("accepted")
    };
    assert!(
        err.to_string().contains("ExceedsMaxSupportedPublishers"),
        "{err}"
    );
    let imu = bus.publisher(&IMU_TOPIC).unwrap();
    assert!(intruder.publisher(&IMU_TOPIC).is_err());
    let notifier = bus.notifier(SCAN).unwrap();
    let Err(err) = intruder.notifier(SCAN) else {
        panic!("accepted")
    };
    assert!(err.to_string().contains("notifier"), "{err}");
    // Each LiDAR's service has its own single writer.
    let bottom = bus.publisher(&SCAN_BOTTOM_TOPIC).unwrap();
    assert!(intruder.publisher(&SCAN_BOTTOM_TOPIC).is_err());
    drop(bottom);
    // Once the writer is gone, its slot is free again.
    drop((scan, imu, notifier));
    assert!(intruder.publisher(&SCAN_TOP_TOPIC).is_ok());
}

#[test]
fn a_service_created_with_room_for_two_writers_is_refused() {
    let prefix = unique_prefix("squat");
    let squatter = NodeBuilder::new()
        .config(&Config::default())
        .create::<ipc::Service>()
        .unwrap();
    let name = ServiceName::new(&service_name(&prefix, SCAN_TOP).unwrap()).unwrap();
    let _squat = squatter
        .service_builder(&name)
        .publish_subscribe::<LidarSample>()
        .history_size(1)
        .subscriber_max_buffer_size(2)
        .max_publishers(2)
        .create()
        .unwrap();
    let exec = Bus::<ipc::Service>::open("exec", &prefix).unwrap();
    let Err(err) = exec.subscriber(&SCAN_TOP_TOPIC) else {
        panic!("accepted")
    };
    assert!(
        matches!(err, BusError::Writers { max: 2, .. }),
        "{err}: want Writers"
    );
    assert!(err.to_string().contains("exactly one"), "{err}");
}

#[test]
fn a_board_that_exists_before_the_executive_is_an_error_naming_its_holder() {
    let prefix = unique_prefix("board-first");
    let intruder = Bus::<ipc::Service>::open("intruder", &prefix).unwrap();
    let _board = intruder.create_output_board(7).unwrap();
    let exec = Bus::<ipc::Service>::open("tunnel-exec", &prefix).unwrap();
    let Err(err) = exec.create_output_board(8) else {
        panic!("accepted")
    };
    let text = err.to_string();
    assert!(matches!(err, BusError::BoardExists { .. }), "{text}");
    let pid = format!("intruder (pid {}, alive)", std::process::id());
    assert!(text.contains(&pid), "{text}");
    // The board announces the epoch of the run that created it.
    let reader = exec.open_output_board().unwrap();
    assert_eq!(reader.epoch(), 7);
    assert_eq!(reader.command().seq, 0);
}

#[test]
fn a_board_held_by_a_reader_of_the_ended_run_is_claimed_once_the_reader_lets_go() {
    let prefix = unique_prefix("board-claim");
    let first = Bus::<ipc::Service>::open("tunnel-exec", &prefix).unwrap();
    let old = first.create_output_board(1).unwrap();
    let (held_tx, held_rx) = std::sync::mpsc::channel();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let reader_prefix = prefix.clone();
    // The plant: it holds the ended run's board until told to let go.
    let plant = std::thread::spawn(move || {
        let bus = Bus::<ipc::Service>::open("plant", &reader_prefix).unwrap();
        let board = bus.open_output_board().unwrap();
        held_tx.send(board.epoch()).unwrap();
        go_rx.recv().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(200));
    });
    assert_eq!(held_rx.recv().unwrap(), 1);
    drop((old, first));
    let second = Bus::<ipc::Service>::open("tunnel-exec", &prefix).unwrap();
    // Still held: a short claim ends in the error naming the holder.
    let short = std::time::Duration::from_millis(50);
    let Err(err) = second.claim_output_board(2, short) else {
        panic!("claimed a board another process holds")
    };
    assert!(err.to_string().contains("plant (pid"), "{err}");
    // Let go while the claim waits: the new run's board is created.
    go_tx.send(()).unwrap();
    let board = second
        .claim_output_board(2, std::time::Duration::from_secs(5))
        .unwrap();
    plant.join().unwrap();
    assert_eq!(second.open_output_board().unwrap().epoch(), 2);
    drop(board);
}

#[test]
fn the_private_root_must_belong_to_this_user_and_be_unwritable_by_others() {
    let dir = std::env::temp_dir().join(format!("writers-root-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // Missing: created with 0750, and the bus works inside it.
    let bus = Bus::<ipc::Service>::open_at("rooted", "rooted", Some(&dir)).unwrap();
    let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o750);
    let publisher = bus.publisher(&IMU_TOPIC).unwrap();
    let subscriber = bus.subscriber(&IMU_TOPIC).unwrap();
    let mut s = ImuSample::zeroed();
    s.seq = 3;
    publisher.send_copy(s).unwrap();
    assert_eq!(subscriber.receive().unwrap().unwrap().seq, 3);
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_some(),
        "iceoryx2 wrote nothing under its root"
    );
    drop((publisher, subscriber, bus));
    // Group- or world-writable: refused.
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    let Err(err) = Bus::<ipc::Service>::open_at("rooted", "rooted", Some(&dir)) else {
        panic!("accepted")
    };
    assert!(
        err.to_string().contains("lets group or others write"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
