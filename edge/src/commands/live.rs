//! The live graph and its feeds: `run` (the supervised node graph), `devices`, a recording
//! replayed onto the bus (`replay`), what the bus carries (`bus-monitor`), and a tracked
//! recording replayed to OpenIGTLink clients (`igtl-replay`) or a serial port (`serial-replay`).

use std::path::{Path, PathBuf};

use sonotrack_edge::refine::model::{Precision, RefineModel};
use sonotrack_shared::session::SessionReader;

use crate::commands::{bar, parse_speed};
use crate::RunArgs;

pub(crate) fn run_graph(args: &RunArgs) -> Result<bool, String> {
    use sonotrack_edge::bus::{clean_up_dead_nodes, BusQos, Stream};
    use sonotrack_edge::nodes::Stop;
    use sonotrack_edge::supervisor::{graph, supervise, EdgeConfig, RecordConfig, RefineConfig, SerialConfig, Source};
    let RunArgs { config, replay, speed, record, igtl_port, igtl_wait_clients, serial, refine, run_dir, report } = args;
    let (config, replay, record, serial, run_dir, report) =
        (config.as_deref(), replay.as_deref(), record.as_deref(), serial.as_deref(), run_dir.as_deref(), report.as_deref());
    let (igtl_port, igtl_wait_clients) = (*igtl_port, *igtl_wait_clients);
    parse_speed(speed)?;
    let mut cfg = match config {
        Some(p) => EdgeConfig::load(p).map_err(|e| e.to_string())?,
        None => EdgeConfig::default(),
    };
    if let Some(dir) = record {
        cfg.record = Some(RecordConfig { dir: dir.to_path_buf() });
    }
    if let Some(port) = igtl_port {
        cfg.igtl.port = port;
    }
    if let Some(n) = igtl_wait_clients {
        cfg.igtl.wait_clients = n;
    }
    if let Some(port) = serial {
        cfg.serial = Some(SerialConfig { port: port.to_path_buf(), baud: cfg.serial.as_ref().map_or(115_200, |s| s.baud) });
    }
    if let Some(models) = refine {
        let c = cfg.refine.take().unwrap_or_default();
        cfg.refine = Some(RefineConfig { models: models.clone(), ..c });
    }
    // A model that cannot load would only show as a refine node dying over and over.
    if let Some(r) = &cfg.refine {
        let precision = if r.precision == "int8" { Precision::Int8 } else { Precision::F32 };
        RefineModel::load(&r.models, precision).map_err(|e| format!("run: the refinement: {e}"))?;
    }
    let calibration: PathBuf = match (&cfg.calibration, replay) {
        (Some(c), _) => c.clone(),
        (None, Some(r)) => r.to_path_buf(),
        (None, None) => return Err("run: give --replay SESSION.mcap, or --config edge.toml with a calibration".into()),
    };
    let devices = cfg.devices.clone();
    let source = match (replay, &devices) {
        (Some(session), _) => Source::Replay { session, speed },
        (None, Some(d)) => Source::Devices(d),
        (None, None) => return Err("run: the config has no [devices] and no --replay was given".into()),
    };
    let run_dir =
        run_dir.map(Path::to_path_buf).unwrap_or_else(|| std::env::temp_dir().join(format!("sonotrack-run-{}", std::process::id())));
    std::fs::create_dir_all(&run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
    // The nodes read the calibration from a file of its own, not each from the whole recording.
    let calibration = if calibration.extension().is_some_and(|e| e == "mcap") {
        let cal = sonotrack_edge::nodes::load_calibration(&calibration).map_err(|e| e.to_string())?;
        let path = run_dir.join("calibration.toml");
        std::fs::write(&path, cal.to_toml_string().map_err(|e| e.to_string())?).map_err(|e| format!("{}: {e}", path.display()))?;
        path
    } else {
        calibration
    };
    let nodes = graph(source, &calibration, &cfg);
    let cleaned = clean_up_dead_nodes();
    let qos = BusQos::default();
    let footprint: usize = Stream::ALL.iter().chain(Stream::MJPEG.iter()).map(|s| qos.footprint_bytes(*s)).sum();
    eprintln!(
        "bus: 5 frame services, shared memory up to {:.1} MiB for frames; {cleaned} dead nodes cleaned up; {} nodes",
        footprint as f64 / (1 << 20) as f64,
        nodes.len()
    );
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let mut summary = supervise(nodes, &run_dir, &stop).map_err(|e| e.to_string())?;
    let mut value = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
    value["shared_memory_frame_bytes"] = footprint.into();
    let json = serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?;
    println!("{json}");
    if let Some(p) = report {
        std::fs::write(p, &json).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    summary.reports.clear();
    Ok(summary.failed.is_empty())
}

pub(crate) fn devices() -> Result<bool, String> {
    use sonotrack_edge::capture::{choose_mode, video_devices, Role, V4l2Device};
    let found = video_devices();
    if found.is_empty() {
        println!("no V4L2 devices (/dev/video*)");
    }
    for path in found {
        let name = path.display().to_string();
        match V4l2Device::open(&path).and_then(|d| Ok((d.card()?, d.modes()?))) {
            Err(e) => println!("{e}"),
            Ok((card, modes)) => {
                println!("{name}: {card}, {} modes", modes.len());
                for role in [Role::Camera, Role::Grabber] {
                    match choose_mode(&name, role, &modes) {
                        Ok(m) => println!("  as {role:?}: {m}"),
                        Err(e) => println!("  as {role:?}: {e}"),
                    }
                }
            }
        }
    }
    Ok(true)
}

pub(crate) fn bus_replay(input: &Path, speed: &str, wait_subscribers: usize, report_to: Option<&Path>) -> Result<bool, String> {
    use sonotrack_edge::bus::{clean_up_dead_nodes, node, BusQos, Stream};
    let speed = parse_speed(speed)?;
    // A recording cut short (a crash, a full disk) replays up to its damage, which is named.
    let session = sonotrack_shared::session::SessionReader::open(input).map_err(|e| e.to_string())?;
    let cleaned = clean_up_dead_nodes();
    let qos = BusQos::default();
    let footprint: usize = Stream::ALL.iter().chain(Stream::MJPEG.iter()).map(|s| qos.footprint_bytes(*s)).sum();
    eprintln!("bus: 5 frame services, shared memory up to {:.1} MiB; {cleaned} dead nodes cleaned up", footprint as f64 / (1 << 20) as f64);
    let node = node("sonotrack-replay").map_err(|e| e.to_string())?;
    let s = sonotrack_edge::replay::replay(&session, &node, &qos, speed, wait_subscribers, std::time::Duration::from_secs(10))
        .map_err(|e| e.to_string())?;
    println!(
        "{}: published {} left, {} right, {} US frames in {:.1} s ({} undecodable skipped)",
        input.display(),
        s.frames[0],
        s.frames[1],
        s.frames[2],
        s.seconds,
        s.undecodable.iter().sum::<u64>()
    );
    if let Some(p) = report_to {
        let json = serde_json::json!({"frames": s.frames, "undecodable": s.undecodable, "seconds": s.seconds, "subscribers": s.subscribers, "cpu_s": sonotrack_edge::supervisor::cpu_seconds()});
        std::fs::write(p, json.to_string()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(true)
}

pub(crate) fn bus_monitor(timeout_s: f64, json: bool) -> Result<bool, String> {
    use sonotrack_edge::bus::{node, BusQos, FrameSubscriber, Stream, Wakeup};
    let node = node("sonotrack-bus-monitor").map_err(|e| e.to_string())?;
    let qos = BusQos::default();
    let wake = Wakeup::new(&node, &Stream::ALL.map(|s| s.service_name()), &qos).map_err(|e| e.to_string())?;
    let mut subs: Vec<FrameSubscriber> =
        Stream::ALL.iter().map(|s| FrameSubscriber::create(&node, *s, &qos)).collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    eprintln!("listening on {}", Stream::ALL.map(|s| s.service_name()).join(", "));
    // FNV-1a over every pixel, so a test can check the bytes read in place are the ones sent.
    let mut checksums = [0xcbf2_9ce4_8422_2325u64; 3];
    let begun = std::time::Instant::now();
    while begun.elapsed().as_secs_f64() < timeout_s && !subs.iter().all(|s| s.stats.ended) {
        let mut idle = true;
        for (k, sub) in subs.iter_mut().enumerate() {
            while let Some(()) = sub
                .receive(|_, pixels| {
                    for &b in pixels {
                        checksums[k] = (checksums[k] ^ b as u64).wrapping_mul(0x100_0000_01b3);
                    }
                })
                .map_err(|e| e.to_string())?
            {
                idle = false;
            }
        }
        if idle {
            wake.wait(sonotrack_edge::nodes::IDLE_WAKE).map_err(|e| e.to_string())?;
        }
    }
    let report: Vec<serde_json::Value> = subs
        .iter()
        .zip(checksums)
        .map(|(s, c)| {
            serde_json::json!({
                "service": s.stream().service_name(),
                "received": s.stats.received,
                "missed": s.stats.missed,
                "device_dropped": s.stats.device_dropped,
                "ended": s.stats.ended,
                "checksum": format!("{c:016x}"),
            })
        })
        .collect();
    if json {
        println!("{}", serde_json::Value::Array(report));
    } else {
        for r in &report {
            println!(
                "{}: {} frames, {} missed, {} dropped by the device{}",
                r["service"].as_str().unwrap_or(""),
                r["received"],
                r["missed"],
                r["device_dropped"],
                if r["ended"] == true { "" } else { ", not ended" }
            );
        }
    }
    Ok(subs.iter().all(|s| s.stats.ended))
}

pub(crate) fn igtl_replay(input: &Path, bind: std::net::IpAddr, port: u16, speed: &str, wait_clients: usize) -> Result<bool, String> {
    use sonotrack_edge::transport::igtl::IgtlServer;
    use sonotrack_shared::session::topics;
    let speed = parse_speed(speed)?;
    // A recording cut short (a crash, a full disk) is served up to its damage, which is named.
    let reader = SessionReader::open(input).map_err(|e| e.to_string())?;
    let mut messages = sonotrack_edge::recording::igtl_stream(&reader).map_err(|e| e.to_string())?;
    let server = IgtlServer::bind(std::net::SocketAddr::new(bind, port)).map_err(|e| e.to_string())?;
    let (probes, frames) = (reader.count(topics::PROBE_POSE), reader.count(topics::US_IMAGE));
    eprintln!("OpenIGTLink on {}: {probes} probe poses and {frames} US frames to send", server.local_addr());
    while server.clients() < wait_clients {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pb = bar("serving");
    pb.set_length(frames);
    let mut pace = sonotrack_edge::replay::Pace::new(speed);
    while let Some(m) = messages.next() {
        let (t, m) = m.map_err(|e| e.to_string())?;
        pace.wait_for(t);
        match speed {
            Some(_) => server.broadcast(m),
            // As fast as the clients that keep up take it.
            None => server.offer(m, std::time::Duration::from_millis(200)),
        }
        pb.set_position(messages.frames_sent());
    }
    server.flush(std::time::Duration::from_secs(10));
    pb.finish_and_clear();
    let s = server.stats();
    println!(
        "{}: {} clients; {} messages queued to them, {} skipped (a client too slow), {} clients dropped; {:.1} s",
        server.local_addr(),
        s.clients_accepted,
        s.messages_queued,
        s.messages_skipped,
        s.clients_dropped,
        pace.begun.elapsed().as_secs_f64()
    );
    Ok(true)
}

pub(crate) fn serial_replay(input: &Path, port: &Path, baud: u32, speed: &str) -> Result<bool, String> {
    use sonotrack_edge::transport::serial::{open_port, SerialLink};
    let speed = parse_speed(speed)?;
    // A recording cut short (a crash, a full disk) is sent up to its damage, which is named.
    let reader = SessionReader::open(input).map_err(|e| e.to_string())?;
    let poses = sonotrack_edge::recording::image_pose_stream(&reader).map_err(|e| e.to_string())?;
    let mut link =
        SerialLink::new(open_port(port, baud, std::time::Duration::from_millis(1)).map_err(|e| e.to_string())?, port.display().to_string());
    let pb = bar("sending");
    pb.set_length(reader.count(sonotrack_shared::session::topics::US_IMAGE));
    let mut pace = sonotrack_edge::replay::Pace::new(speed);
    let (mut events, mut sent, mut valid) = (0, 0usize, 0usize);
    for p in poses {
        let p = p.map_err(|e| e.to_string())?;
        pace.wait_for(p.capture_ns);
        link.send_pose(&p).map_err(|e| e.to_string())?;
        sent += 1;
        valid += usize::from(p.valid);
        for e in link.events().map_err(|e| e.to_string())? {
            events += 1;
            pb.println(format!(
                "holder event {} (#{})",
                match e.kind {
                    sonotrack_shared::wire::EventKind::RecordButton => "record button",
                },
                e.sequence
            ));
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    let stats = link.stats();
    println!(
        "{}: sent {} US frame poses ({} valid, {} invalid) in {:.1} s; {} holder events; {} damaged frames received ({} bytes dropped)",
        port.display(),
        sent,
        valid,
        sent - valid,
        pace.begun.elapsed().as_secs_f64(),
        events,
        stats.damaged(),
        stats.bytes_discarded
    );
    Ok(true)
}
