//! The event loop every process runs.

use crate::PlumbingError;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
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

/// One input of the loop: a listener with an optional deadline.
pub struct Input<'a> {
    listener: &'a Listener<ipc::Service>,
    deadline: Option<Duration>,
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

impl<'a> WaitLoop<'a> {
    /// A loop with no inputs yet.
    pub fn new() -> Self {
        Self {
            inputs: Vec::new(),
            timers: Vec::new(),
        }
    }

    /// Adds an input (a subscriber's listener); returns its index for
    /// [`LoopEvent::Ready`] / [`LoopEvent::DeadlineMissed`].
    pub fn input(
        &mut self,
        listener: &'a Listener<ipc::Service>,
        deadline: Option<Duration>,
    ) -> usize {
        self.inputs.push(Input { listener, deadline });
        self.inputs.len() - 1
    }

    /// Adds a periodic timer; returns its index for [`LoopEvent::Timer`].
    pub fn timer(&mut self, period: Duration) -> usize {
        self.timers.push(period);
        self.timers.len() - 1
    }

    /// Runs until SIGINT/SIGTERM or until `on_event` returns [`Control::Stop`].
    ///
    /// On a notification the listener is drained first (so the wait set does
    /// not wake again for the same event), then `on_event(Ready(i))` is called,
    /// which should drain the subscriber.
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
        let mut timer_guards = Vec::with_capacity(self.timers.len());
        for period in &self.timers {
            timer_guards.push(waitset.attach_interval(*period).map_err(|e| wait_err(&e))?);
        }
        let mut listener_error = None;
        let mut on_wake = |id: iceoryx2::waitset::WaitSetAttachmentId<ipc::Service>| {
            for (i, guard) in input_guards.iter().enumerate() {
                if id.has_event_from(guard) {
                    // Consume the notifications; the samples stay queued.
                    if let Err(e) = self.inputs[i].listener.try_wait(|_| {}) {
                        listener_error = Some(format!("{e:?}"));
                        return CallbackProgression::Stop;
                    }
                    return progression(on_event(LoopEvent::Ready(i)));
                }
                if id.has_missed_deadline(guard) {
                    return progression(on_event(LoopEvent::DeadlineMissed(i)));
                }
            }
            for (i, guard) in timer_guards.iter().enumerate() {
                if id.has_event_from(guard) {
                    return progression(on_event(LoopEvent::Timer(i)));
                }
            }
            CallbackProgression::Continue
        };
        let result = loop {
            match waitset
                .wait_and_process_once(&mut on_wake)
                .map_err(|e| wait_err(&e))?
            {
                WaitSetRunResult::AllEventsHandled => continue,
                // The wait returns "interrupted" for any signal that ends an
                // epoll wait with EINTR, SIGCONT and SIGCHLD included. Only
                // SIGINT and SIGTERM end the loop: a process resumed after
                // SIGSTOP keeps running.
                WaitSetRunResult::Interrupt => match SignalHandler::last_signal() {
                    Some(NonFatalFetchableSignal::Interrupt) => break WaitSetRunResult::Interrupt,
                    Some(NonFatalFetchableSignal::Terminate) => {
                        break WaitSetRunResult::TerminationRequest;
                    }
                    _ => continue,
                },
                other => break other,
            }
        };
        if let Some(e) = listener_error {
            return Err(PlumbingError::Wait(format!("listener failed: {e}")));
        }
        Ok(match result {
            WaitSetRunResult::Interrupt => LoopExit::Interrupted,
            WaitSetRunResult::TerminationRequest => LoopExit::Terminated,
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => LoopExit::Stopped,
        })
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

fn progression(c: Control) -> CallbackProgression {
    match c {
        Control::Continue => CallbackProgression::Continue,
        Control::Stop => CallbackProgression::Stop,
    }
}
