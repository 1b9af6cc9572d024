//! How the control thread hands its events to the io thread without ever blocking and without
//! losing what matters: the answers to requests, the commands for the hand, stops and faults.
//! Those are vital; a vital event that finds the queue full waits on the control thread, in
//! order, in a fixed backlog sent first at the next poll (and, should even that fill, the
//! latest fault and the latest stop answer are still kept). Ordinary events (mode changes,
//! reports) leave the last [`VITAL_EVENT_SLOTS`] of the queue free and are dropped, counted,
//! beyond. Allocation-free.

use crate::state_machine::Event;
use heapless::Deque;
use heapless::spsc::Producer;

/// Slots of the event queue only vital events may take.
pub const VITAL_EVENT_SLOTS: usize = 8;
/// Vital events the control thread keeps while the queue is full.
pub const VITAL_BACKLOG: usize = 64;

/// Whether `event` must reach the other thread: it answers a request, commands the hand or the
/// arm's recovery, or is a stop's answer or a fault. Mode changes (the snapshot shows the mode),
/// load reports and the grasp-missed notice (its motion's end says it again) are not.
pub fn vital(event: &Event) -> bool {
    !matches!(
        event,
        Event::ModeChanged { .. }
            | Event::LoadIdentified { .. }
            | Event::LoadReleased { .. }
            | Event::GraspMissed { .. }
            | Event::Stopping { .. }
    )
}

/// The control thread's end of the event queue, with what it holds back.
pub struct EventHandover<'q> {
    queue: Producer<'q, Event>,
    backlog: Deque<Event, VITAL_BACKLOG>,
    /// The latest fault and stop answer that found even the backlog full.
    last_fault: Option<Event>,
    last_stopped: Option<Event>,
    dropped: u64,
}

impl<'q> EventHandover<'q> {
    /// The handover onto `queue`.
    pub fn new(queue: Producer<'q, Event>) -> Self {
        Self {
            queue,
            backlog: Deque::new(),
            last_fault: None,
            last_stopped: None,
            dropped: 0,
        }
    }

    /// Events dropped so far (ordinary ones, and vital ones beyond the backlog).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Vital events waiting on this thread.
    pub fn held(&self) -> usize {
        self.backlog.len()
            + usize::from(self.last_fault.is_some())
            + usize::from(self.last_stopped.is_some())
    }

    /// Sends what is held back, then `events`.
    pub fn send(&mut self, events: &[Event]) {
        while let Some(e) = self.backlog.pop_front() {
            if let Err(e) = self.queue.enqueue(e) {
                let _ = self.backlog.push_front(e);
                break;
            }
        }
        if self.backlog.is_empty() {
            for slot in [&mut self.last_fault, &mut self.last_stopped] {
                if let Some(e) = slot.take()
                    && let Err(e) = self.queue.enqueue(e)
                {
                    *slot = Some(e);
                }
            }
        }
        for e in events {
            if vital(e) {
                self.send_vital(*e);
            } else if self.held() == 0
                && self.queue.capacity() - self.queue.len() > VITAL_EVENT_SLOTS
            {
                let _ = self.queue.enqueue(*e);
            } else {
                self.dropped += 1;
            }
        }
    }

    fn send_vital(&mut self, event: Event) {
        let queued = self.held() == 0 && self.queue.enqueue(event).is_ok();
        if queued || self.backlog.push_back(event).is_ok() {
            return;
        }
        match event {
            Event::Faulted { .. } => self.last_fault = Some(event),
            Event::Stopped { .. } => self.last_stopped = Some(event),
            _ => {}
        }
        self.dropped += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heapless::spsc::Queue;
    use shm_types::ControllerMode;

    fn resumed(request_id: u64) -> Event {
        Event::Resumed {
            request_id,
            at: [0.0; 7],
        }
    }

    #[test]
    fn answers_wait_in_order_while_the_queue_is_full_and_mode_changes_give_way() {
        let mut queue: Queue<Event, 16> = Queue::new();
        let (tx, mut rx) = queue.split();
        let mut out = EventHandover::new(tx);
        let mode = Event::ModeChanged {
            mode: ControllerMode::Holding,
        };
        // 15 fit; 30 more answers wait; mode changes are dropped once the queue is nearly full.
        for k in 0..45 {
            out.send(&[resumed(k), mode]);
        }
        assert!(out.held() >= 30, "{}", out.held());
        let mut seen = Vec::new();
        loop {
            while let Some(e) = rx.dequeue() {
                seen.push(e);
            }
            if out.held() == 0 {
                break;
            }
            out.send(&[]);
        }
        let answers: Vec<u64> = seen
            .iter()
            .filter_map(|e| match e {
                Event::Resumed { request_id, .. } => Some(*request_id),
                _ => None,
            })
            .collect();
        assert_eq!(
            answers,
            (0..45).collect::<Vec<_>>(),
            "every answer, in order"
        );
        assert!(out.dropped() >= 38, "{}", out.dropped());
        assert_eq!(out.held(), 0);
    }
}
