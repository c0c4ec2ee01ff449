//! The blocking client: connect, identify, synchronise clocks, stream scans,
//! reconnect.
//!
//! [`UrgClient::next_scan`] is the one call a driver loop needs: it connects
//! when there is no session (at most once per
//! [`ClientConfig::reconnect_interval`]), identifies the sensor (VV, PP, II;
//! on a reconnect the product and serial must match the first connection),
//! synchronises the clocks (TM0, several TM1, TM2), starts MD or ME, and
//! returns scans one by one. An error is returned as it happens, once; if it
//! leaves the session unusable ([`Error::needs_reconnect`]: I/O error,
//! disconnect, stall, error status, sensor restart) the session is dropped
//! and the next call reconnects. Every wait is bounded by a read timeout:
//! a silent sensor gives [`Error::Timeout`], never a hang.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use crate::decoder::{Decoder, Frame, Limits};
use crate::error::{Error, StatusCode};
use crate::protocol::{
    Command, Reply, ScanCommand, ScanFrame, ScanRequest, SensorParams, SensorState, TmMode,
    VersionInfo, parse_reply,
};
use crate::time::{ClockFilter, FilterConfig, StampUnwrapper, TmAnchor, TmSample, TmSync};
use crate::transport::{Connector, Transport};

/// Which part of the scan to ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanSettings {
    /// MD (distances) or ME (distances and intensities); MS works too.
    pub command: ScanCommand,
    /// First step; `None` for PP's AMIN.
    pub first_step: Option<u16>,
    /// Last step; `None` for PP's AMAX.
    pub last_step: Option<u16>,
    /// Cluster count (0..=99).
    pub cluster: u8,
    /// Scans skipped between two sent (0..=9).
    pub interval: u8,
}

impl Default for ScanSettings {
    fn default() -> Self {
        ScanSettings {
            command: ScanCommand::Md,
            first_step: None,
            last_step: None,
            cluster: 1,
            interval: 0,
        }
    }
}

impl ScanSettings {
    /// The continuous request for a sensor with parameters `params`.
    pub fn request(&self, params: &SensorParams) -> ScanRequest {
        let full = params.full_scan(self.command);
        ScanRequest {
            first_step: self.first_step.unwrap_or(full.first_step),
            last_step: self.last_step.unwrap_or(full.last_step),
            cluster: self.cluster,
            interval: self.interval,
            count: 0,
            ..full
        }
    }
}

/// Settings of [`UrgClient`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClientConfig {
    /// How long one command may take to be answered.
    pub command_timeout: Duration,
    /// How long without a complete scan counts as a stall (the UTM-30LX
    /// sends one every 25 ms).
    pub stall_timeout: Duration,
    /// Least time between two connection attempts.
    pub reconnect_interval: Duration,
    /// Number of TM1 round trips in a clock synchronisation.
    pub tm_round_trips: usize,
    /// What to scan.
    pub scan: ScanSettings,
    /// The clock filter's settings.
    pub filter: FilterConfig,
    /// The decoder's bounds.
    pub limits: Limits,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            command_timeout: Duration::from_secs(1),
            stall_timeout: Duration::from_millis(500),
            reconnect_interval: Duration::from_millis(200),
            tm_round_trips: 10,
            scan: ScanSettings::default(),
            filter: FilterConfig::default(),
            limits: Limits::default(),
        }
    }
}

/// One scan, ready to use.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Counts scans returned by this client, from 0.
    pub sequence: u64,
    /// The request the scan answers.
    pub request: ScanRequest,
    /// The sensor's raw 24-bit stamp, ms, at step 0.
    pub sensor_stamp: u32,
    /// The stamp unwrapped (monotonic within one connection), ms.
    pub sensor_time_ms: u64,
    /// Host time of step 0 (host clock, s), the latency removed; see
    /// [`crate::time`].
    pub host_time: f64,
    /// Host time at which the scan was received, s.
    pub received_at: f64,
    /// Angle of the first value, radians (PP geometry).
    pub angle_min: f64,
    /// Angle between consecutive values, radians.
    pub angle_increment: f64,
    /// Time between consecutive values, s (for motion correction).
    pub time_increment: f64,
    /// Ranges in metres; `NaN` where there is no return (below DMIN: the
    /// sensor's error codes; above DMAX).
    pub ranges_m: Vec<f32>,
    /// The distances as sent, mm, error codes included.
    pub raw_mm: Vec<u32>,
    /// Intensities (ME), one per value.
    pub intensities: Option<Vec<u32>>,
}

impl Scan {
    /// Angle of value `i`, radians.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }
}

/// What a clock synchronisation found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncReport {
    /// The anchor given to the clock filter.
    pub anchor: TmAnchor,
    /// The shortest TM1 round trip, s.
    pub best_round_trip: f64,
    /// Number of round trips made.
    pub round_trips: usize,
}

struct Session<T> {
    transport: T,
    streaming: Option<ScanRequest>,
}

/// The blocking client, generic over how it connects. See the module
/// documentation.
pub struct UrgClient<C: Connector> {
    connector: C,
    config: ClientConfig,
    session: Option<Session<C::Transport>>,
    decoder: Decoder,
    pending: VecDeque<(Result<Frame, Error>, f64)>,
    epoch: Instant,
    identity: Option<VersionInfo>,
    params: Option<SensorParams>,
    state: Option<SensorState>,
    unwrapper: StampUnwrapper,
    filter: ClockFilter,
    last_sync: Option<SyncReport>,
    last_attempt: Option<Instant>,
    sequence: u64,
    buf: Vec<u8>,
}

impl<C: Connector> UrgClient<C> {
    /// A client that will connect through `connector`; nothing happens
    /// until the first call that needs the sensor.
    pub fn new(connector: C, config: ClientConfig) -> UrgClient<C> {
        UrgClient {
            connector,
            config,
            session: None,
            decoder: Decoder::new(config.limits),
            pending: VecDeque::new(),
            epoch: Instant::now(),
            identity: None,
            params: None,
            state: None,
            unwrapper: StampUnwrapper::new(),
            filter: ClockFilter::new(config.filter),
            last_sync: None,
            last_attempt: None,
            sequence: 0,
            buf: vec![0; 8192],
        }
    }

    /// Sets the origin of the host clock (host times are seconds since
    /// `epoch`; by default the client's creation).
    pub fn with_epoch(mut self, epoch: Instant) -> UrgClient<C> {
        self.epoch = epoch;
        self
    }

    /// The current host time, s since the epoch.
    pub fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// The settings.
    pub fn config(&self) -> &ClientConfig {
        &self.config
    }

    /// Whether a session is open.
    pub fn is_connected(&self) -> bool {
        self.session.is_some()
    }

    /// VV of the sensor (kept across reconnects: the identity checked).
    pub fn identity(&self) -> Option<&VersionInfo> {
        self.identity.as_ref()
    }

    /// PP of the sensor: all scan geometry.
    pub fn params(&self) -> Option<&SensorParams> {
        self.params.as_ref()
    }

    /// II as read at the last connection.
    pub fn state(&self) -> Option<&SensorState> {
        self.state.as_ref()
    }

    /// The clock filter (offset, rate, latency).
    pub fn clock_filter(&self) -> &ClockFilter {
        &self.filter
    }

    /// The last clock synchronisation.
    pub fn last_sync(&self) -> Option<SyncReport> {
        self.last_sync
    }

    /// Closes the session (without telling the sensor).
    pub fn disconnect(&mut self) {
        self.session = None;
        self.decoder.reset();
        self.pending.clear();
    }

    /// Opens a session and sets it up: [`UrgClient::open`],
    /// [`UrgClient::identify`], [`UrgClient::sync_time`],
    /// [`UrgClient::start`]. On error the session is closed.
    pub fn connect(&mut self) -> Result<(), Error> {
        self.last_attempt = Some(Instant::now());
        let result = self
            .open()
            .and_then(|_| self.identify().map(|_| ()))
            .and_then(|_| self.sync_time().map(|_| ()))
            .and_then(|_| self.start());
        if result.is_err() {
            self.disconnect();
        }
        result
    }

    /// Opens the transport and stops any scan stream a previous session
    /// left running (QT).
    pub fn open(&mut self) -> Result<(), Error> {
        self.disconnect();
        let transport = self
            .connector
            .connect()
            .map_err(|e| Error::io(format!("connecting to {}", self.connector.describe()), e))?;
        self.session = Some(Session {
            transport,
            streaming: None,
        });
        self.unwrapper.reset();
        self.filter.reset();
        self.command(Command::Quit)?;
        Ok(())
    }

    /// VV, PP and II. On a reconnect the product and serial must be the
    /// ones seen first ([`Error::IdentityChanged`] otherwise).
    pub fn identify(&mut self) -> Result<&VersionInfo, Error> {
        let Reply::Version(version) = self.command(Command::Version)?.0 else {
            return Err(unexpected("VV"));
        };
        if let Some(first) = &self.identity
            && (first.product != version.product || first.serial != version.serial)
        {
            return Err(Error::IdentityChanged {
                expected: first.identity(),
                found: version.identity(),
            });
        }
        let Reply::Parameters(params) = self.command(Command::Parameters)?.0 else {
            return Err(unexpected("PP"));
        };
        let Reply::State(state) = self.command(Command::State)?.0 else {
            return Err(unexpected("II"));
        };
        self.params = Some(params);
        self.state = Some(state);
        Ok(self.identity.insert(version))
    }

    /// Clock synchronisation (§8.6): TM0, `tm_round_trips` x TM1, TM2; the
    /// anchor goes to the clock filter. Stops a running stream first.
    pub fn sync_time(&mut self) -> Result<SyncReport, Error> {
        if self.session.as_ref().is_some_and(|s| s.streaming.is_some()) {
            self.stop()?;
        }
        match self.command(Command::Time(TmMode::Enter)) {
            Ok(_) => {}
            // "02": already in adjust mode (left so by an earlier session).
            Err(Error::Status { code, .. }) if code == StatusCode(*b"02") => {}
            Err(e) => return Err(e),
        }
        let mut tm = TmSync::new();
        let n = self.config.tm_round_trips.max(1);
        // The timer reads whole milliseconds, so round trips made back to
        // back (microseconds apart on a LAN) all bound the same millisecond
        // and leave the anchor +-0.5 ms uncertain. Starting each a whole
        // number of milliseconds (at least the round trip, so a slow USB
        // link keeps the pattern) plus 1/n ms after the one before walks
        // their phase across the millisecond in n steps; the intersection
        // (see `TmSync`) is then about 1/n ms wide.
        let mut previous: Option<TmSample> = None;
        for _ in 0..n {
            if let Some(p) = previous {
                let whole_ms = (p.round_trip() * 1e3).ceil().max(1.0);
                let due = p.host_send + (whole_ms + 1.0 / n as f64) * 1e-3;
                let wait = due - self.now();
                if wait > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(wait));
                }
            }
            let send = self.now();
            let (reply, recv) = self.command(Command::Time(TmMode::Request))?;
            let Reply::Time(raw) = reply else {
                return Err(unexpected("TM1"));
            };
            let sensor_ms = self.unwrapper.unwrap(raw).map_err(|j| Error::TimeJump {
                from: j.from,
                to: j.to,
            })?;
            let sample = TmSample {
                host_send: send,
                host_recv: recv,
                sensor_ms,
            };
            tm.add(sample);
            previous = Some(sample);
        }
        self.command(Command::Time(TmMode::Leave))?;
        let (Some(anchor), Some(best)) = (tm.anchor(), tm.best()) else {
            return Err(unexpected("TM1"));
        };
        self.filter.set_anchor(anchor);
        let report = SyncReport {
            anchor,
            best_round_trip: best.round_trip(),
            round_trips: tm.len(),
        };
        self.last_sync = Some(report);
        Ok(report)
    }

    /// Starts the continuous scan of [`ClientConfig::scan`].
    pub fn start(&mut self) -> Result<(), Error> {
        let Some(params) = &self.params else {
            return Err(Error::InvalidRequest(
                "start before identify: the scan range comes from PP".into(),
            ));
        };
        let mut request = self.config.scan.request(params);
        if !request.command.is_continuous() {
            request.command = ScanCommand::Md;
        }
        match self.command(Command::Scan(request))?.0 {
            Reply::ScanStarted(_) => {}
            _ => {
                return Err(unexpected(&crate::error::symbol_str(
                    request.command.symbol(),
                )));
            }
        }
        if let Some(s) = self.session.as_mut() {
            s.streaming = Some(request);
        }
        Ok(())
    }

    /// Stops the stream (QT) and switches the laser off.
    pub fn stop(&mut self) -> Result<(), Error> {
        self.command(Command::Quit)?;
        if let Some(s) = self.session.as_mut() {
            s.streaming = None;
        }
        Ok(())
    }

    /// One scan of the whole range (BM, then GD or GE), outside a stream.
    pub fn single_scan(&mut self, intensities: bool) -> Result<Scan, Error> {
        let Some(params) = self.params.clone() else {
            return Err(Error::InvalidRequest("single_scan before identify".into()));
        };
        match self.command(Command::LaserOn) {
            Ok(_) => {}
            Err(Error::Status { code, .. }) if code == StatusCode(*b"02") => {}
            Err(e) => return Err(e),
        }
        let command = if intensities {
            ScanCommand::Ge
        } else {
            ScanCommand::Gd
        };
        let request = ScanRequest {
            cluster: self.config.scan.cluster,
            ..self.config.scan.request(&params)
        };
        let request = ScanRequest { command, ..request };
        let (reply, recv) = self.command(Command::Scan(request))?;
        let Reply::Scan(frame) = reply else {
            return Err(unexpected("GD"));
        };
        self.make_scan(&params, frame, recv)
    }

    /// The next scan of the running stream, waiting at most
    /// [`ClientConfig::stall_timeout`]. Does not connect; see
    /// [`UrgClient::next_scan`].
    pub fn read_scan(&mut self) -> Result<Scan, Error> {
        let Some(request) = self.session.as_ref().and_then(|s| s.streaming) else {
            return Err(Error::InvalidRequest(
                "read_scan without a running stream".into(),
            ));
        };
        let Some(params) = self.params.clone() else {
            return Err(Error::InvalidRequest("read_scan before identify".into()));
        };
        let deadline = Instant::now() + self.config.stall_timeout;
        loop {
            let (frame, recv) = self.read_frame(deadline, "waiting for a scan")?;
            let frame = frame?;
            match parse_reply(&frame)? {
                Reply::Scan(scan)
                    if scan.request.command == request.command
                        && scan.request.first_step == request.first_step
                        && scan.request.last_step == request.last_step
                        && scan.request.cluster == request.cluster =>
                {
                    return self.make_scan(&params, scan, recv);
                }
                // Stray answers (a late ack, a scan of an older request).
                _ => continue,
            }
        }
    }

    /// The next scan, connecting (or reconnecting) first when there is no
    /// session. Errors are returned once; the session is dropped when the
    /// error calls for it, so the next call reconnects.
    pub fn next_scan(&mut self) -> Result<Scan, Error> {
        if self.session.as_ref().is_none_or(|s| s.streaming.is_none()) {
            if let Some(t) = self.last_attempt {
                let since = t.elapsed();
                if since < self.config.reconnect_interval {
                    // A blocking client must wait somewhere between attempts.
                    std::thread::sleep(self.config.reconnect_interval - since);
                }
            }
            self.connect()?;
        }
        let result = self.read_scan();
        if let Err(e) = &result
            && e.needs_reconnect()
        {
            self.disconnect();
        }
        result
    }

    fn make_scan(
        &mut self,
        params: &SensorParams,
        frame: ScanFrame,
        recv: f64,
    ) -> Result<Scan, Error> {
        let sensor_time_ms =
            self.unwrapper
                .unwrap(frame.timestamp)
                .map_err(|j| Error::TimeJump {
                    from: j.from,
                    to: j.to,
                })?;
        self.filter.add(sensor_time_ms, recv);
        let host_time = self.filter.event_time(sensor_time_ms).unwrap_or(recv);
        let request = frame.request;
        let c = request.cluster_size() as f64;
        let scan = Scan {
            sequence: self.sequence,
            request,
            sensor_stamp: frame.timestamp,
            sensor_time_ms,
            host_time,
            received_at: recv,
            angle_min: params.angle_of_value(&request, 0),
            angle_increment: params.step_angle() * c,
            time_increment: params.step_time(c),
            ranges_m: frame.ranges.iter().map(|&mm| params.range_m(mm)).collect(),
            raw_mm: frame.ranges,
            intensities: frame.intensities,
        };
        self.sequence += 1;
        Ok(scan)
    }

    /// Sends `command` and waits for its answer (the frame whose echo is
    /// the command line), discarding anything else; returns the parsed
    /// reply and the host time it was received.
    fn command(&mut self, command: Command) -> Result<(Reply, f64), Error> {
        let line = command.line(None)?;
        let mut bytes = line.clone().into_bytes();
        bytes.push(b'\n');
        let context = format!("waiting for the answer to {line}");
        let Some(session) = self.session.as_mut() else {
            return Err(Error::Disconnected { context });
        };
        session
            .transport
            .write_all(&bytes)
            .and_then(|_| session.transport.flush())
            .map_err(|e| Error::io(format!("sending {line}"), e))?;
        let deadline = Instant::now() + self.config.command_timeout;
        loop {
            let (frame, recv) = self.read_frame(deadline, &context)?;
            // Garbled or stray frames are skipped while waiting.
            let Ok(frame) = frame else { continue };
            if frame.echo() != line {
                continue;
            }
            return parse_reply(&frame).map(|r| (r, recv));
        }
    }

    /// The next decoded frame (or framing error) and its receive time.
    fn read_frame(
        &mut self,
        deadline: Instant,
        context: &str,
    ) -> Result<(Result<Frame, Error>, f64), Error> {
        let started = Instant::now();
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Ok(item);
            }
            let Some(session) = self.session.as_mut() else {
                return Err(Error::Disconnected {
                    context: context.to_string(),
                });
            };
            let now = Instant::now();
            if now >= deadline {
                return Err(Error::Timeout {
                    context: context.to_string(),
                    after: now.duration_since(started),
                });
            }
            session
                .transport
                .set_read_timeout(Some((deadline - now).max(Duration::from_millis(1))))
                .map_err(|e| Error::io("setting the read timeout", e))?;
            match session.transport.read(&mut self.buf) {
                Ok(0) => {
                    return Err(Error::Disconnected {
                        context: context.to_string(),
                    });
                }
                Ok(n) => {
                    let t = self.epoch.elapsed().as_secs_f64();
                    self.decoder.push(&self.buf[..n]);
                    while let Some(item) = self.decoder.next_frame() {
                        self.pending.push_back((item, t));
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(Error::io(context.to_string(), e)),
            }
        }
    }
}

fn unexpected(command: &str) -> Error {
    Error::Malformed {
        command: command.to_string(),
        line: 0,
        reason: "the answer is not of the kind the command gives".into(),
    }
}
