//! The steady state of the LiDAR path never allocates: decoding a full MD
//! scan with the parser, and the driver's poll loop streaming from the
//! emulator (counted on the driver's thread; the emulator and the plant run
//! on others).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use tunnel_lidar::scip::{Event, ReplyParser, write};
use tunnel_lidar::{DecodedScan, Driver, DriverConfig, Emulator, ScanSink, SensorParams};
use tunnel_test_support::{CountingAllocator, assert_counting, count_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

struct Count {
    scans: u64,
    last_stamp_ns: u64,
}

impl ScanSink for Count {
    fn scan(&mut self, s: &DecodedScan) {
        self.scans += 1;
        self.last_stamp_ns = s.stamp_ns;
    }
}

/// One test only, so no other test of this binary allocates on a thread we count.
#[test]
fn decoding_and_streaming_never_allocate() {
    assert_counting();

    // The parser on a full UST-10LX scan.
    let values: Vec<u32> = (0..1081).map(|i| 20 + i * 27).collect();
    let mut reply = Vec::new();
    write::scan(&mut reply, b"MD0000108001000", b"99", 1234, &values, 3);
    let mut parser = ReplyParser::new(1081);
    let (decoded, seen) = count_allocations(|| {
        let mut n = 0;
        for _ in 0..100 {
            let mut rest = &reply[..];
            while !rest.is_empty() {
                let (used, ev) = parser.feed(rest);
                rest = &rest[used..];
                if let Some(Event::Scan(s)) = ev {
                    n += usize::from(s.ranges_mm == &values[..]);
                }
            }
        }
        n
    });
    assert_eq!(decoded, 100);
    assert_eq!(seen.thread, 0, "parser allocated");

    // The driver streaming from the emulator.
    let g = SensorParams::ust10lx().geometry(0.0, [0.0; 3]);
    let emu = Arc::new(Emulator::start("127.0.0.1:0", &g, 40.0).unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let plant = {
        let (emu, stop) = (Arc::clone(&emu), Arc::clone(&stop));
        std::thread::spawn(move || {
            let ranges = vec![2.5f32; 1081];
            let start = Instant::now();
            let mut k = 0u32;
            while !stop.load(Ordering::Relaxed) {
                emu.push(&ranges, 25 * k);
                k += 1;
                let next = start + Duration::from_millis(25 * u64::from(k));
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            }
        })
    };
    // Recording its wire bytes: the tap is preallocated, its reader drains on another
    // thread.
    let (tap, mut wire) = tunnel_ipc::wire_tap::wire_tap(1 << 18);
    let mut driver = Driver::new(DriverConfig::new(emu.local_addr(), g, 40.0))
        .unwrap()
        .with_wire_tap(tap);
    driver.connect().unwrap();
    let drained = Arc::new(AtomicBool::new(false));
    let recorder = {
        let done = Arc::clone(&drained);
        std::thread::spawn(move || {
            let (mut bytes, mut reads) = (Vec::new(), 0u64);
            while !done.load(Ordering::Relaxed) {
                while wire.pop(&mut bytes).is_some() {
                    reads += 1;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            reads
        })
    };
    let mut sink = Count {
        scans: 0,
        last_stamp_ns: 0,
    };
    // Warm-up: the first scans after the connection.
    while sink.scans < 5 {
        driver.poll(&mut sink).unwrap();
    }
    let ((), seen) = count_allocations(|| {
        while sink.scans < 45 {
            driver.poll(&mut sink).unwrap();
        }
    });
    stop.store(true, Ordering::Relaxed);
    plant.join().unwrap();
    drained.store(true, Ordering::Relaxed);
    assert!(
        recorder.join().unwrap() > 40,
        "the wire tap saw too few reads"
    );
    assert_eq!(driver.wire_dropped(), 0);
    assert!(sink.last_stamp_ns > 0);
    assert_eq!(
        seen.thread, 0,
        "the driver's poll loop allocated over 40 scans"
    );
}
