//! The event loop every process runs.

use crate::PlumbingError;
use crate::Subscriber;
use crate::timerfd::{TimerFd, monotonic_ns};
use crate::wake::{AdaptiveSpin, ArrivalPredictor, Found, Wake};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_posix::signal::NonFatalFetchableSignal;
use ipc_types::Message;
use std::time::Duration;

/// What woke the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEvent {
    /// Input `i` was notified: its listener is already drained, its samples
    /// are waiting in its subscriber.
    Ready(usize),
    /// Input `i` stayed silent for longer than its deadline.
    DeadlineMissed(usize),
    /// Timer `i` fired.
    Timer(usize),
}

/// What the callback wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Keep waiting.
    Continue,
    /// Leave the loop.
    Stop,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopExit {
    /// SIGINT.
    Interrupted,
    /// SIGTERM.
    Terminated,
    /// The callback returned [`Control::Stop`].
    Stopped,
}

/// One input of the loop: a listener with an optional deadline, and how
/// the loop waits for it.
struct Input<'a> {
    listener: &'a Listener<ipc::Service>,
    deadline: Option<Duration>,
    wake: Wake,
    /// True when the input's buffer holds a sample (for every strategy but
    /// [`Wake::Event`]).
    probe: Option<Box<dyn Fn() -> bool + 'a>>,
}

impl Input<'_> {
    fn has_samples(&self) -> bool {
        self.probe.as_ref().is_none_or(|p| p())
    }
}

/// Waits on an iceoryx2 `WaitSet` and dispatches wake-ups.
pub struct WaitLoop<'a> {
    inputs: Vec<Input<'a>>,
    timers: Vec<Duration>,
}

impl<'a> Default for WaitLoop<'a> {
    fn default() -> Self {
        Self::new()
    }
}

/// What one `WaitSet` wake-up reported, collected inside iceoryx2's callback
/// and handled after it (the poll windows call back outside it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fired {
    Input(usize),
    Deadline(usize),
    Timer(usize),
    Window,
    /// The tick that looks for signals taken by other threads.
    SignalTick,
}

/// The learning state of one input.
enum Learner {
    None,
    Predictive(ArrivalPredictor),
    Adaptive(AdaptiveSpin),
}

impl<'a> WaitLoop<'a> {
    /// A loop with no inputs yet.
    pub fn new() -> Self {
        Self {
            inputs: Vec::new(),
            timers: Vec::new(),
        }
    }

    /// Adds an input (a subscriber's listener) woken by its event; returns
    /// its index for [`LoopEvent::Ready`] / [`LoopEvent::DeadlineMissed`].
    pub fn input(
        &mut self,
        listener: &'a Listener<ipc::Service>,
        deadline: Option<Duration>,
    ) -> usize {
        self.inputs.push(Input {
            listener,
            deadline,
            wake: Wake::Event,
            probe: None,
        });
        self.inputs.len() - 1
    }

    /// Adds a subscriber as an input woken by `wake` (see [`Wake`]); returns
    /// its index as [`WaitLoop::input`] does. Under every strategy the
    /// callback sees [`LoopEvent::Ready`] only when samples are waiting.
    pub fn subscriber<M: Message>(
        &mut self,
        subscriber: &'a Subscriber<M>,
        deadline: Option<Duration>,
        wake: Wake,
    ) -> usize {
        self.inputs.push(Input {
            listener: subscriber.listener(),
            deadline,
            wake,
            // Polled by receiving (the sample waits in the subscriber for
            // the callback's drain), not by `has_samples`.
            probe: (wake != Wake::Event)
                .then(|| Box::new(move || subscriber.poll()) as Box<dyn Fn() -> bool + 'a>),
        });
        self.inputs.len() - 1
    }

    /// Adds a periodic timer; returns its index for [`LoopEvent::Timer`].
    /// It ticks on a nanosecond grid (a timerfd), not on epoll's
    /// milliseconds.
    pub fn timer(&mut self, period: Duration) -> usize {
        self.timers.push(period);
        self.timers.len() - 1
    }

    /// Runs until SIGINT/SIGTERM or until `on_event` returns [`Control::Stop`].
    ///
    /// On a notification the listener is drained first (so the wait set does
    /// not wake again for the same event), then `on_event(Ready(i))` is called,
    /// which should drain the subscriber. Inputs added with
    /// [`WaitLoop::subscriber`] may instead be found by polling (their
    /// notification is then consumed by the next wait, which keeps their
    /// deadline honest, and does not call back again).
    pub fn run(
        &self,
        mut on_event: impl FnMut(LoopEvent) -> Control,
    ) -> Result<LoopExit, PlumbingError> {
        let wait_err = |e: &dyn std::fmt::Debug| PlumbingError::Wait(format!("{e:?}"));
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| wait_err(&e))?;
        let mut input_guards = Vec::with_capacity(self.inputs.len());
        for input in &self.inputs {
            let guard = match input.deadline {
                Some(d) => waitset.attach_deadline(input.listener, d),
                None => waitset.attach_notification(input.listener),
            }
            .map_err(|e| wait_err(&e))?;
            input_guards.push(guard);
        }
        let timer_fds = self
            .timers
            .iter()
            .map(|period| {
                let t = TimerFd::new()?;
                t.arm_periodic(*period)?;
                Ok(t)
            })
            .collect::<Result<Vec<_>, PlumbingError>>()?;
        let mut timer_guards = Vec::with_capacity(timer_fds.len());
        for t in &timer_fds {
            timer_guards.push(waitset.attach_notification(t).map_err(|e| wait_err(&e))?);
        }
        let window_timer = TimerFd::new()?;
        let window_guard = waitset
            .attach_notification(&window_timer)
            .map_err(|e| wait_err(&e))?;
        // A signal handled on another thread of the process (a library's
        // worker) does not interrupt this thread's wait: the handler's
        // record is looked at after every wake, and this tick bounds how
        // long an idle loop takes to see it.
        let signal_tick = TimerFd::new()?;
        signal_tick.arm_periodic(SIGNAL_TICK)?;
        let signal_guard = waitset
            .attach_notification(&signal_tick)
            .map_err(|e| wait_err(&e))?;
        let mut poller = Poller::new(&self.inputs);

        let mut fired = Vec::with_capacity(8);
        let result = 'outer: loop {
            let busy = poller.has_busy();
            if !busy {
                poller.arm(&window_timer)?;
            }
            fired.clear();
            let collect = |id: iceoryx2::waitset::WaitSetAttachmentId<ipc::Service>| {
                for (i, guard) in input_guards.iter().enumerate() {
                    if id.has_event_from(guard) {
                        fired.push(Fired::Input(i));
                    } else if id.has_missed_deadline(guard) {
                        fired.push(Fired::Deadline(i));
                    }
                }
                for (i, guard) in timer_guards.iter().enumerate() {
                    if id.has_event_from(guard) {
                        fired.push(Fired::Timer(i));
                    }
                }
                if id.has_event_from(&window_guard) {
                    fired.push(Fired::Window);
                }
                if id.has_event_from(&signal_guard) {
                    fired.push(Fired::SignalTick);
                }
                CallbackProgression::Continue
            };
            let waited = if busy {
                waitset.wait_and_process_once_with_timeout(collect, Duration::ZERO)
            } else {
                waitset.wait_and_process_once(collect)
            };
            match waited.map_err(|e| wait_err(&e))? {
                WaitSetRunResult::AllEventsHandled => {}
                // The wait returns "interrupted" for any signal that ends an
                // epoll wait with EINTR, SIGCONT and SIGCHLD included. Only
                // SIGINT and SIGTERM end the loop: a process resumed after
                // SIGSTOP keeps running.
                WaitSetRunResult::Interrupt => match crate::signals::take_termination() {
                    Some(NonFatalFetchableSignal::Interrupt) => break WaitSetRunResult::Interrupt,
                    Some(NonFatalFetchableSignal::Terminate) => {
                        break WaitSetRunResult::TerminationRequest;
                    }
                    _ => continue,
                },
                other => break other,
            }
            match crate::signals::take_termination() {
                Some(NonFatalFetchableSignal::Interrupt) => break WaitSetRunResult::Interrupt,
                Some(NonFatalFetchableSignal::Terminate) => {
                    break WaitSetRunResult::TerminationRequest;
                }
                _ => {}
            }
            for f in fired.iter().copied() {
                let control = match f {
                    Fired::Input(i) => {
                        // Consume the notifications; the samples stay queued.
                        if let Err(e) = self.inputs[i].listener.try_wait(|_| {}) {
                            return Err(PlumbingError::Wait(format!("listener failed: {e:?}")));
                        }
                        poller.by_event(i, &mut on_event)
                    }
                    Fired::Deadline(i) => on_event(LoopEvent::DeadlineMissed(i)),
                    Fired::Timer(i) => {
                        timer_fds[i].clear();
                        on_event(LoopEvent::Timer(i))
                    }
                    Fired::Window => {
                        window_timer.clear();
                        poller.poll_windows(&mut on_event)
                    }
                    Fired::SignalTick => {
                        signal_tick.clear();
                        Control::Continue
                    }
                };
                if control == Control::Stop {
                    break 'outer WaitSetRunResult::StopRequest;
                }
            }
            if busy && poller.poll_busy(&mut on_event) == Control::Stop {
                break WaitSetRunResult::StopRequest;
            }
        };
        poller.log_stats();
        Ok(match result {
            WaitSetRunResult::Interrupt => LoopExit::Interrupted,
            WaitSetRunResult::TerminationRequest => LoopExit::Terminated,
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => LoopExit::Stopped,
        })
    }
}

/// How often an otherwise idle loop looks for a SIGINT/SIGTERM that another
/// thread of the process took (see [`crate::signals`]).
const SIGNAL_TICK: Duration = Duration::from_millis(100);

/// Slack over the timer's lead within which a window about to open is
/// waited for by polling.
const MIN_LEAD_SLACK_NS: u64 = 50_000;

/// How long a poll window waits for the notification that follows a sample
/// it found (the sender's `notify` is a syscall after the send).
const NOTIFICATION_GRACE_NS: u64 = 200_000;

/// Polls `listener`'s descriptor (without consuming) until it is readable
/// or `max_ns` passed.
#[allow(unsafe_code)]
fn await_readable(listener: &Listener<ipc::Service>, max_ns: u64) {
    use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;
    // SAFETY: the descriptor belongs to the listener, which outlives this call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let until = monotonic_ns() + max_ns;
    loop {
        let mut pfd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, a zero timeout: the call never blocks.
        let n = unsafe { libc::poll(&mut pfd, 1, 0) };
        if n != 0 || monotonic_ns() >= until {
            return;
        }
        std::hint::spin_loop();
    }
}

/// The polling side of the loop: the learners of the inputs and the
/// windows they ask for.
struct Poller<'l, 'a> {
    inputs: &'l [Input<'a>],
    learners: Vec<Learner>,
    /// The window timer's lead over the earliest window: how late the timer
    /// wakes the process, learned (mean lateness).
    lead: Lead,
    /// Monotonic time the window timer was armed for.
    armed_for: Option<u64>,
    /// Notifications whose sample polling had found already (each consumed
    /// by a wait, with or without falling asleep first).
    stale_wakes: u64,
}

/// Running mean and mean absolute deviation of the window timer's lateness.
struct Lead {
    mean_ns: f64,
    dev_ns: f64,
}

impl Lead {
    fn ns(&self) -> u64 {
        // The mean only: a wake-up later than that eats into the window's
        // early margin, which is there for the sender's jitter anyway.
        self.mean_ns as u64
    }
    fn observe(&mut self, late_ns: f64) {
        // A wake-up late by more than a millisecond is a preemption, not the
        // hand-over to learn.
        let late_ns = late_ns.clamp(0.0, 1_000_000.0);
        self.dev_ns += ((late_ns - self.mean_ns).abs() - self.dev_ns) / 16.0;
        self.mean_ns += (late_ns - self.mean_ns) / 16.0;
    }
}

impl<'l, 'a> Poller<'l, 'a> {
    fn new(inputs: &'l [Input<'a>]) -> Self {
        let learners = inputs
            .iter()
            .map(|i| match i.wake {
                Wake::Predictive => Learner::Predictive(ArrivalPredictor::new()),
                Wake::Adaptive => Learner::Adaptive(AdaptiveSpin::default()),
                Wake::Event | Wake::Busy => Learner::None,
            })
            .collect();
        Self {
            inputs,
            learners,
            // A first guess of a VM's timer wake-up; learned from the first
            // windows on.
            lead: Lead {
                mean_ns: 30_000.0,
                dev_ns: 10_000.0,
            },
            armed_for: None,
            stale_wakes: 0,
        }
    }

    fn has_busy(&self) -> bool {
        self.inputs.iter().any(|i| i.wake == Wake::Busy)
    }

    /// Arms the window timer for the earliest window, less the timer's lead.
    fn arm(&mut self, timer: &TimerFd) -> Result<(), PlumbingError> {
        let now = monotonic_ns();
        let mut earliest: Option<u64> = None;
        for learner in &mut self.learners {
            if let Learner::Predictive(p) = learner {
                if let Some((_, close)) = p.window()
                    && close < now
                {
                    p.window_missed(now);
                }
                if let Some((open, _)) = p.window() {
                    earliest = Some(earliest.map_or(open, |e: u64| e.min(open)));
                }
            }
        }
        match earliest {
            Some(open) => {
                let at = open.saturating_sub(self.lead.ns());
                if self.armed_for != Some(at) {
                    timer.arm_at(at)?;
                    self.armed_for = Some(at);
                }
            }
            None if self.armed_for.is_some() => {
                timer.disarm()?;
                self.armed_for = None;
            }
            None => {}
        }
        Ok(())
    }

    /// Input `i` was notified.
    fn by_event(&mut self, i: usize, on_event: &mut impl FnMut(LoopEvent) -> Control) -> Control {
        let input = &self.inputs[i];
        // A sample found by polling leaves its notification behind.
        if !input.has_samples() {
            self.stale_wakes += 1;
            return Control::Continue;
        }
        let now = monotonic_ns();
        // The sample first, the learning after it (as in the poll windows).
        let control = on_event(LoopEvent::Ready(i));
        match &mut self.learners[i] {
            Learner::Predictive(p) => p.arrived(now, Found::Event),
            Learner::Adaptive(a) => a.arrived(now, Found::Event),
            Learner::None => {}
        }
        if control == Control::Stop {
            return Control::Stop;
        }
        self.after_sample(i, on_event)
    }

    /// Adaptive inputs: poll a learned while for the next sample of a burst.
    fn after_sample(
        &mut self,
        i: usize,
        on_event: &mut impl FnMut(LoopEvent) -> Control,
    ) -> Control {
        let Learner::Adaptive(a) = &mut self.learners[i] else {
            return Control::Continue;
        };
        loop {
            let spin = a.spin_ns();
            if spin == 0 {
                return Control::Continue;
            }
            let until = monotonic_ns() + spin;
            let found = loop {
                if self.inputs[i].has_samples() {
                    break Some(monotonic_ns());
                }
                if monotonic_ns() >= until {
                    break None;
                }
                std::hint::spin_loop();
            };
            let Some(t) = found else {
                return Control::Continue;
            };
            let control = on_event(LoopEvent::Ready(i));
            a.arrived(t, Found::Polling);
            if control == Control::Stop {
                return Control::Stop;
            }
        }
    }

    /// The window timer fired: poll every open window until its sample is
    /// there or it closes.
    fn poll_windows(&mut self, on_event: &mut impl FnMut(LoopEvent) -> Control) -> Control {
        let start = monotonic_ns();
        let lead_ns = self.lead.ns() + MIN_LEAD_SLACK_NS;
        if let Some(armed) = self.armed_for.take() {
            self.lead.observe(start as f64 - armed as f64);
        }
        loop {
            let now = monotonic_ns();
            let mut open_windows = 0;
            for i in 0..self.inputs.len() {
                let Learner::Predictive(p) = &mut self.learners[i] else {
                    continue;
                };
                let Some((open, close)) = p.window() else {
                    continue;
                };
                if now < open {
                    // Woken ahead of the window (the lead is a guess):
                    // wait for it here rather than in another timer round,
                    // if it is the one the timer was armed for.
                    if open - now <= lead_ns {
                        open_windows += 1;
                    }
                    continue;
                }
                if self.inputs[i].has_samples() {
                    // The sample first, the learning after it: on a core
                    // woken shortly before, the learning's cold code costs
                    // microseconds.
                    let control = on_event(LoopEvent::Ready(i));
                    p.arrived(now, Found::Polling);
                    p.polled(now.saturating_sub(start));
                    if control == Control::Stop {
                        return Control::Stop;
                    }
                    // The sender notifies right after the sample: wait for
                    // that notification here (it usually comes within
                    // microseconds; at most NOTIFICATION_GRACE_NS), so that
                    // the next wait consumes it at once instead of falling
                    // asleep and waking again for it.
                    await_readable(self.inputs[i].listener, NOTIFICATION_GRACE_NS);
                } else if now > close {
                    p.polled(now.saturating_sub(start));
                    p.window_missed(now);
                } else {
                    open_windows += 1;
                }
            }
            if open_windows == 0 {
                return Control::Continue;
            }
            std::hint::spin_loop();
        }
    }

    /// Busy inputs: one pass over their buffers.
    fn poll_busy(&mut self, on_event: &mut impl FnMut(LoopEvent) -> Control) -> Control {
        // Many polls per zero-timeout wait: the wait is a syscall, the poll
        // a few loads from shared memory.
        for _ in 0..256 {
            for (i, input) in self.inputs.iter().enumerate() {
                if input.wake == Wake::Busy
                    && input.has_samples()
                    && on_event(LoopEvent::Ready(i)) == Control::Stop
                {
                    return Control::Stop;
                }
            }
            std::hint::spin_loop();
        }
        Control::Continue
    }

    fn log_stats(&self) {
        for (i, learner) in self.learners.iter().enumerate() {
            match learner {
                Learner::Predictive(p) => {
                    let s = p.stats();
                    tracing::debug!(
                        input = i,
                        period_us = p.period_ns().map(|p| p / 1e3),
                        caught = s.caught,
                        early = s.early,
                        late = s.late,
                        busy = s.busy,
                        learning = s.learning,
                        polled_ms = s.polled_ns as f64 / 1e6,
                        stale_wakes = self.stale_wakes,
                        early_us = p.margins_ns().0 / 1e3,
                        late_us = p.margins_ns().1 / 1e3,
                        timer_late_mean_us = self.lead.mean_ns / 1e3,
                        timer_late_dev_us = self.lead.dev_ns / 1e3,
                        "predictive wake-up"
                    );
                }
                Learner::Adaptive(a) => tracing::debug!(
                    input = i,
                    caught = a.caught,
                    by_event = a.by_event,
                    "adaptive wake-up"
                ),
                Learner::None => {}
            }
        }
    }
}

impl<'a> WaitLoop<'a> {
    /// Like [`WaitLoop::run`] for a callback that can fail: the first error
    /// ends the loop and is returned.
    pub fn try_run<E: From<PlumbingError>>(
        &self,
        mut on_event: impl FnMut(LoopEvent) -> Result<Control, E>,
    ) -> Result<LoopExit, E> {
        let mut failure = None;
        let exit = self.run(|event| match on_event(event) {
            Ok(control) => control,
            Err(e) => {
                failure = Some(e);
                Control::Stop
            }
        })?;
        failure.map_or(Ok(exit), Err)
    }
}
