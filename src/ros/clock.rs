//! The node's ROS time: the wall clock, or with `use_sim_time: true` the time of the last
//! `/clock` message (`rosgraph_msgs/Clock`), as rclcpp's `TimeSource` does: 0 until the first
//! message, then whatever the simulator publishes (paused, faster or slower than real time).
use super::msgs::Time;
use std::sync::{Arc, Mutex};

/// Where stamps come from; cheap to clone (clones share the simulated time).
#[derive(Debug, Clone, Default)]
pub struct Clock {
    /// `Some` with `use_sim_time`: the last `/clock` time.
    sim: Option<Arc<Mutex<Time>>>,
}

impl Clock {
    /// The wall clock ([`Time::now`]).
    pub fn wall() -> Clock {
        Clock { sim: None }
    }

    /// A simulated clock at 0 until [`Clock::set`].
    pub fn sim() -> Clock {
        Clock {
            sim: Some(Arc::default()),
        }
    }

    /// Whether this is a simulated clock.
    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }

    /// The current ROS time.
    pub fn now(&self) -> Time {
        match &self.sim {
            None => Time::now(),
            Some(t) => *t.lock().unwrap_or_else(|e| e.into_inner()),
        }
    }

    /// A `/clock` message arrived (ignored by the wall clock).
    pub fn set(&self, t: Time) {
        if let Some(s) = &self.sim {
            *s.lock().unwrap_or_else(|e| e.into_inner()) = t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sim_clock_is_zero_then_the_last_clock_message_and_clones_share_it() {
        let c = Clock::sim();
        assert!(c.now().is_zero());
        let other = c.clone();
        other.set(Time {
            sec: 42,
            nanosec: 5,
        });
        assert_eq!(
            c.now(),
            Time {
                sec: 42,
                nanosec: 5
            }
        );
        let wall = Clock::wall();
        wall.set(Time { sec: 1, nanosec: 0 });
        assert!(
            wall.now().sec > 1_000_000_000,
            "the wall clock ignores /clock"
        );
    }
}
