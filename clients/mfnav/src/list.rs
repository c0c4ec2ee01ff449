//! `mfnav list` and `mfnav info TOPIC`: the services of a running stack, as
//! `ros2 topic list -v` and `ros2 topic info` show a ROS graph: type,
//! publishers, subscribers, buffers, and the rate measured over a window.

use anyhow::bail;
use ipc_types::{DEFAULT_NAMESPACE, Message, Qos, Topic, with_message_type};
use mfnav_plumbing::{ServiceInfo, Stack, Subscriber, service_infos};
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Arguments of `mfnav list`.
#[derive(clap::Args)]
pub struct ListArgs {
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    namespace: String,
    /// Seconds over which each topic's rate is measured (0: no rates).
    #[arg(long = "window-s", alias = "window", default_value_t = 1.0)]
    window: f64,
    /// One JSON object per service instead of a table.
    #[arg(long)]
    json: bool,
}

/// Arguments of `mfnav info`.
#[derive(clap::Args)]
pub struct InfoArgs {
    /// The topic (the service's name after the namespace; not only the
    /// stack's own topics).
    topic: String,
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    namespace: String,
    /// Seconds over which the rate is measured (0: no rate).
    #[arg(long = "window-s", alias = "window", default_value_t = 1.0)]
    window: f64,
    /// A JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The stack's message type of a service: the topic whose type has the
/// service's type name.
fn message_topic(type_name: &str) -> Option<Topic> {
    Topic::ALL
        .into_iter()
        .find(|&t| with_message_type!(t, M => <M as Message>::type_name()) == type_name)
}

/// The stack's topic whose settings the service has (the settings a
/// subscriber must ask for to open it).
fn qos_topic(info: &ServiceInfo) -> Option<Topic> {
    Topic::ALL.into_iter().find(|t| {
        let q: Qos = t.qos();
        (
            q.max_subscriber_buffer,
            q.history,
            q.max_publishers,
            q.max_subscribers,
        ) == (
            info.subscriber_buffer,
            info.history,
            info.max_publishers,
            info.max_subscribers,
        )
    })
}

/// Samples received so far by a subscriber of any message type.
type Counter = Box<dyn FnMut() -> u64>;

fn counter<M: Message>(stack: &Stack, info: &ServiceInfo, qos: Topic) -> Option<Counter> {
    let sub: Subscriber<M> = stack.subscriber_on::<M>(&info.name, qos).ok()?;
    let mut n = 0u64;
    Some(Box::new(move || {
        let _ = sub.drain(|_| n += 1);
        n
    }))
}

/// The rate of every service (samples per second over `window`), where
/// this process can subscribe to it: a stack message type, settings of a
/// stack topic, and room for one more subscriber.
fn rates(stack: &Stack, infos: &[ServiceInfo], window: f64) -> Vec<Option<f64>> {
    if window <= 0.0 {
        return vec![None; infos.len()];
    }
    let mut counters: Vec<Option<Counter>> = infos
        .iter()
        .map(|info| {
            let full = info.subscribers.is_some_and(|n| n >= info.max_subscribers);
            let (Some(t), Some(q)) = (message_topic(&info.type_name), qos_topic(info)) else {
                return None;
            };
            if full {
                return None;
            }
            with_message_type!(t, M => counter::<M>(stack, info, q))
        })
        .collect();
    // A late subscriber receives the history; it is not traffic.
    for c in counters.iter_mut().flatten() {
        c();
    }
    let start = Instant::now();
    let mut base: Vec<u64> = counters
        .iter_mut()
        .map(|c| c.as_mut().map_or(0, |c| c()))
        .collect();
    // Drained often enough that no buffer (2 samples for particles) fills.
    while start.elapsed().as_secs_f64() < window {
        std::thread::sleep(Duration::from_millis(20));
        for c in counters.iter_mut().flatten() {
            c();
        }
    }
    let wall = start.elapsed().as_secs_f64();
    counters
        .iter_mut()
        .zip(base.iter_mut())
        .map(|(c, b)| c.as_mut().map(|c| (c() - *b) as f64 / wall))
        .collect()
}

fn count(v: Option<usize>) -> String {
    v.map_or("-".into(), |n| n.to_string())
}

fn info_json(info: &ServiceInfo, rate: Option<f64>) -> Value {
    json!({
        "service": info.name, "topic": info.topic, "type": info.type_name,
        "payload_bytes": info.payload_size, "publishers": info.publishers,
        "subscribers": info.subscribers, "nodes": info.nodes,
        "max_publishers": info.max_publishers, "max_subscribers": info.max_subscribers,
        "subscriber_buffer": info.subscriber_buffer, "history": info.history,
        "rate_hz": rate,
    })
}

/// Runs `mfnav list`.
pub fn run_list(args: ListArgs) -> anyhow::Result<()> {
    let stack = Stack::open(&args.namespace, "mfnav-list")?;
    let infos = service_infos(&stack)?;
    if infos.is_empty() {
        eprintln!(
            "no services in namespace {:?} (is a stack running?)",
            args.namespace
        );
        return Ok(());
    }
    let rates = rates(&stack, &infos, args.window);
    if args.json {
        for (info, rate) in infos.iter().zip(&rates) {
            println!("{}", info_json(info, *rate));
        }
        return Ok(());
    }
    println!(
        "{:<14} {:<32} {:>4} {:>4} {:>9}",
        "topic", "type", "pub", "sub", "rate"
    );
    for (info, rate) in infos.iter().zip(&rates) {
        println!(
            "{:<14} {:<32} {:>4} {:>4} {:>9}",
            info.topic,
            info.type_name,
            count(info.publishers),
            count(info.subscribers),
            rate.map_or("-".into(), |r| format!("{r:.1} Hz"))
        );
    }
    Ok(())
}

/// Runs `mfnav info`.
pub fn run_info(args: InfoArgs) -> anyhow::Result<()> {
    let stack = Stack::open(&args.namespace, "mfnav-info")?;
    let infos = service_infos(&stack)?;
    let Some(info) = infos.iter().find(|i| i.topic == args.topic) else {
        let have: Vec<&str> = infos.iter().map(|i| i.topic.as_str()).collect();
        bail!(
            "no service {}/{} now; the namespace has: {}",
            args.namespace,
            args.topic,
            if have.is_empty() {
                "nothing (is a stack running?)".to_string()
            } else {
                have.join(", ")
            }
        );
    };
    let rate = rates(&stack, std::slice::from_ref(info), args.window)[0];
    if args.json {
        println!("{}", info_json(info, rate));
        return Ok(());
    }
    println!("service:      {}", info.name);
    println!(
        "type:         {} ({} bytes)",
        info.type_name, info.payload_size
    );
    println!(
        "publishers:   {} (at most {})",
        count(info.publishers),
        info.max_publishers
    );
    println!(
        "subscribers:  {} (at most {})",
        count(info.subscribers),
        info.max_subscribers
    );
    println!("processes:    {}", info.nodes);
    println!(
        "buffers:      {} samples per subscriber, oldest overwritten; history {}",
        info.subscriber_buffer, info.history
    );
    println!(
        "rate:         {}",
        rate.map_or("- (not measured)".into(), |r| format!(
            "{r:.1} Hz over {:.1} s",
            args.window
        ))
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stack_type_name_maps_back_to_its_topic() {
        for t in Topic::ALL {
            let name = with_message_type!(t, M => <M as Message>::type_name());
            assert_eq!(message_topic(name), Some(t));
        }
        assert_eq!(message_topic("someone::Else.v1"), None);
    }
}
