//! One model serving several evaluation workers: whatever observations are waiting when the
//! model is free go through one forward pass together ([`TransporterPolicy::act_batch`]).
//!
//! Each worker of a pool holds a [`ServedPolicy`], a `harness::policy::Policy` that sends its
//! observation to the server's thread and waits for the keyframe. The model is loaded once, not
//! once per worker, and a pass over several observations costs less per observation than one
//! each. Keyframe i of a batch is the one the model gives observation i alone (each sample's
//! computation is its own: per-sample tiles and instance norm), so results do not depend on how
//! requests happened to be batched.

use crate::act::TransporterPolicy;
use harness::execute::Keyframe;
use harness::observation::Observation;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

struct Request {
    observation: Observation,
    reply: Sender<Result<Keyframe, String>>,
}

/// How many batches the server ran, and of what sizes (for reports).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServerStats {
    /// batches[k] is the number of forward passes over k + 1 observations.
    pub batches: Vec<usize>,
}

impl ServerStats {
    pub fn observations(&self) -> usize {
        self.batches.iter().enumerate().map(|(k, n)| (k + 1) * n).sum()
    }
}

/// The server's thread and the sending end its clients clone.
pub struct InferenceServer {
    sender: Option<Sender<Request>>,
    thread: Option<JoinHandle<()>>,
    stats: Arc<Mutex<ServerStats>>,
    name: String,
}

impl InferenceServer {
    /// Starts the thread that owns `policy` and answers requests in batches of at most
    /// `max_batch` observations.
    pub fn start(policy: TransporterPolicy, max_batch: usize) -> Self {
        let (sender, receiver) = channel::<Request>();
        let stats = Arc::new(Mutex::new(ServerStats::default()));
        let name = policy.name.clone();
        let counts = stats.clone();
        let max_batch = max_batch.max(1);
        let thread = std::thread::Builder::new()
            .name("inference-server".into())
            .spawn(move || serve(policy, receiver, max_batch, counts))
            .expect("spawning the inference server's thread");
        Self { sender: Some(sender), thread: Some(thread), stats, name }
    }

    /// A policy for one worker, answered by this server.
    pub fn client(&self) -> ServedPolicy {
        ServedPolicy { sender: self.sender.clone().expect("the server is running"), name: self.name.clone() }
    }

    /// The batches run so far.
    pub fn stats(&self) -> ServerStats {
        self.stats.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

impl Drop for InferenceServer {
    /// Stops the thread once every client is gone (its queue then closes).
    fn drop(&mut self) {
        self.sender.take();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn serve(policy: TransporterPolicy, receiver: Receiver<Request>, max_batch: usize, stats: Arc<Mutex<ServerStats>>) {
    // Blocks for the first request; ends when every sender (the server's and its clients') is
    // gone.
    while let Ok(first) = receiver.recv() {
        let mut batch = vec![first];
        while batch.len() < max_batch {
            match receiver.try_recv() {
                Ok(request) => batch.push(request),
                Err(_) => break,
            }
        }
        let size = batch.len();
        let (observations, replies): (Vec<Observation>, Vec<Sender<Result<Keyframe, String>>>) =
            batch.into_iter().map(|r| (r.observation, r.reply)).unzip();
        let answers = answer(&policy, &observations);
        {
            let mut s = stats.lock().unwrap_or_else(|e| e.into_inner());
            if s.batches.len() < size {
                s.batches.resize(size, 0);
            }
            s.batches[size - 1] += 1;
        }
        for (reply, answer) in replies.into_iter().zip(answers) {
            // A client that gave up waiting is no error of the others.
            let _ = reply.send(answer);
        }
    }
}

/// The batch's keyframes; if the batched pass panics, each observation alone, so that only
/// the one that fails gets an error (as it would with a copy of the model per worker) and the
/// server goes on.
fn answer(policy: &TransporterPolicy, observations: &[Observation]) -> Vec<Result<Keyframe, String>> {
    let quiet = std::panic::AssertUnwindSafe(policy);
    if let Ok(keyframes) = std::panic::catch_unwind(|| quiet.act_batch(observations)) {
        return keyframes.into_iter().map(Ok).collect();
    }
    observations
        .iter()
        .map(|o| {
            std::panic::catch_unwind(|| quiet.act(o)).map_err(|panic| {
                let what = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "a panic".into());
                format!("the policy panicked: {what}")
            })
        })
        .collect()
}

/// A worker's handle on an [`InferenceServer`].
pub struct ServedPolicy {
    sender: Sender<Request>,
    name: String,
}

impl harness::policy::Policy for ServedPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String> {
        let (reply, answer) = channel();
        self.sender
            .send(Request { observation: observation.clone(), reply })
            .map_err(|_| "the inference server has stopped".to_string())?;
        answer.recv().map_err(|_| "the inference server stopped before answering".to_string())?
    }
}
