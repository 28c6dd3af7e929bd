//! `cassie_control.RobotLink`: the robot's end of a cassie-io link (iceoryx2 shared memory or
//! Agility's UDP), so a simulator (the MuJoCo bridge) can play Cassie for the robot binary.
//! Robot-out is built from the simulator's state with cassie-io's own conversions in the inverse
//! direction (`CassieOut::set_joint_state`, `set_imu`) on top of `CassieOut::sim_default()`.
//! Only what the robot measures is sent: the heel springs are not (the binary solves them).
//!
//! `cassie_control.CommandLink`: an operator's end of the command service (`{prefix}/command`),
//! so tests and tools can drive `cassie-control --command-source service`.
//! `cassie_control.StatusLink`: an operator's view of the robot binary's status (`{prefix}/status`).

use cassie_io::model::{JointState, NUM_JOINTS};
use cassie_io::{
    CassieOut, CommandLimits, CommandMsg, CommandPublisher, CommandSender, HeaderState, Imu, PacketHeader, RobotTransport, ShmRobot,
    ShmSettings, StatusMsg, StatusSubscriber, TransportError, UdpRobot, UdpSettings, validate_command,
};
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::net::SocketAddr;
use std::time::Duration;

use crate::errors::{CassieControlError, SettingsError, vec_of};

enum Link {
    Shm(ShmRobot),
    Udp(Box<UdpRobot>),
}

impl Link {
    fn t(&mut self) -> &mut dyn RobotTransport {
        match self {
            Link::Shm(l) => l,
            Link::Udp(l) => l.as_mut(),
        }
    }
}

/// The robot's end of a link: `RobotLink("shm", prefix="cassie")` or
/// `RobotLink("udp", local="127.0.0.1:25000", peer="127.0.0.1:25001")`.
/// `send_out(q, v, gyro, accel, radio=None, repeat_header=False)` publishes robot-out;
/// `recv_user_in(timeout=0.0)` returns the newest torques (10,) (N·m, motor order) or None.
#[pyclass(module = "cassie_control", unsendable)]
pub struct RobotLink {
    link: Link,
    header: HeaderState,
    last_header: PacketHeader,
    out: CassieOut,
    received_invalid: u64,
}

fn arr<const N: usize>(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<[f64; N]> {
    let v = vec_of(name, a, N)?;
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

fn io_err(e: TransportError) -> PyErr {
    CassieControlError::new_err(e.to_string())
}

#[pymethods]
impl RobotLink {
    #[new]
    #[pyo3(signature = (transport, prefix="cassie", local="10.10.10.3:25000", peer="10.10.10.100:25001"))]
    fn new(transport: &str, prefix: &str, local: &str, peer: &str) -> PyResult<Self> {
        let link = match transport {
            "shm" => Link::Shm(ShmRobot::new(&ShmSettings::with_prefix(prefix)).map_err(|e| SettingsError::new_err(e.to_string()))?),
            "udp" => {
                let parse = |s: &str| s.parse::<SocketAddr>().map_err(|e| SettingsError::new_err(format!("{s}: {e}")));
                let s = UdpSettings { local: parse(local)?, peer: parse(peer)?, source: None };
                Link::Udp(Box::new(UdpRobot::new(&s).map_err(|e| SettingsError::new_err(e.to_string()))?))
            }
            other => return Err(SettingsError::new_err(format!("transport must be 'shm' or 'udp', got {other:?}"))),
        };
        Ok(Self {
            link,
            header: HeaderState::new(),
            last_header: PacketHeader::default(),
            out: CassieOut::sim_default(),
            received_invalid: 0,
        })
    }

    /// Publishes robot-out from the simulator's state: q (23,) and v (22,) in the model's
    /// coordinates (the 16 joints go to the motors and joint encoders; q[3:7] is the IMU
    /// orientation, wxyz), gyro (3,) rad/s and accel (3,) m/s² (specific force) in the IMU frame,
    /// radio (16,) channels (default: the previous ones; initially channel 8 = 1, motors enabled).
    /// Values are not checked (NaN passes: fault injection). `repeat_header`: resend the last
    /// header (a repeated sequence number); `seq_offset`: subtract this from the sequence number
    /// (a stale one).
    #[pyo3(signature = (q, v, gyro, accel, radio=None, repeat_header=false, seq_offset=0))]
    fn send_out(
        &mut self,
        q: PyReadonlyArrayDyn<'_, f64>,
        v: PyReadonlyArrayDyn<'_, f64>,
        gyro: PyReadonlyArrayDyn<'_, f64>,
        accel: PyReadonlyArrayDyn<'_, f64>,
        radio: Option<PyReadonlyArrayDyn<'_, f64>>,
        repeat_header: bool,
        seq_offset: u8,
    ) -> PyResult<()> {
        let q = arr::<23>("q", &q)?;
        let v = arr::<22>("v", &v)?;
        let mut js = JointState::default();
        js.position.copy_from_slice(&q[7..7 + NUM_JOINTS]);
        js.velocity.copy_from_slice(&v[6..6 + NUM_JOINTS]);
        self.out.set_joint_state(&js);
        self.out.set_imu(&Imu {
            gyro: arr::<3>("gyro", &gyro)?,
            accel: arr::<3>("accel", &accel)?,
            orientation_wxyz: [q[3], q[4], q[5], q[6]],
        });
        if let Some(r) = radio {
            self.out.pelvis.radio.channel = arr::<16>("radio", &r)?;
        }
        let mut h = if repeat_header { self.last_header } else { self.header.next_out() };
        h.seq = h.seq.wrapping_sub(seq_offset);
        self.last_header = h;
        self.link.t().send_out_with_header(&self.out, h).map_err(io_err)
    }

    /// The newest command's torques (10,) (N·m, joint side, motor order), polling up to `timeout`
    /// seconds; None if nothing arrived. Invalid commands are counted and ignored.
    #[pyo3(signature = (timeout=0.0))]
    fn recv_user_in<'py>(&mut self, py: Python<'py>, timeout: f64) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let t = Duration::from_secs_f64(timeout.max(0.0));
        match self.link.t().recv_user_in_timeout(t) {
            Ok(Some(r)) => {
                self.header.on_receive(r.header);
                Ok(Some(PyArray1::from_slice(py, &r.msg.torque)))
            }
            Ok(None) => Ok(None),
            Err(TransportError::Invalid { .. }) => {
                self.received_invalid += 1;
                Ok(None)
            }
            Err(e) => Err(io_err(e)),
        }
    }

    /// Link counters (dict): sent, received, superseded, invalid, repeated, stale, lost, dropped.
    fn stats<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.link.t().stats();
        let d = PyDict::new(py);
        d.set_item("sent", s.sent)?;
        d.set_item("received", s.received)?;
        d.set_item("superseded", s.superseded)?;
        d.set_item("invalid", s.invalid)?;
        d.set_item("repeated", s.repeated)?;
        d.set_item("stale", s.stale)?;
        d.set_item("lost", s.lost)?;
        d.set_item("dropped_wrong_source", s.dropped_wrong_source)?;
        d.set_item("dropped_wrong_length", s.dropped_wrong_length)?;
        Ok(d)
    }
}

/// An operator's end of the command service: `CommandLink(prefix="cassie")`.
/// `send(vx=0, vy=0, yaw_rate=0, rearm=False, damp=False, seq=None, check=True)` publishes one
/// command (m/s, m/s, rad/s) and returns its sequence number; `receivers()` counts the robot
/// binaries listening. A re-arm needs a command without the request first (the robot's edge
/// rule); the publisher must stay open until the robot has read its commands.
#[pyclass(module = "cassie_control", unsendable)]
pub struct CommandLink {
    publisher: CommandPublisher,
    sent: u64,
    delivered: u64,
}

#[pymethods]
impl CommandLink {
    #[new]
    #[pyo3(signature = (prefix="cassie"))]
    fn new(prefix: &str) -> PyResult<Self> {
        let publisher = CommandPublisher::new(&ShmSettings::with_prefix(prefix)).map_err(|e| SettingsError::new_err(e.to_string()))?;
        Ok(Self { publisher, sent: 0, delivered: 0 })
    }

    /// Publishes one command. `seq`: use this sequence number instead of the next one (fault
    /// injection: a stale or repeated number). `check`: validate against the default bounds
    /// first (SettingsError naming the field); False sends anything (fault injection).
    /// Returns the sequence number sent.
    #[pyo3(signature = (vx=0.0, vy=0.0, yaw_rate=0.0, rearm=false, damp=false, seq=None, check=true))]
    fn send(&mut self, vx: f64, vy: f64, yaw_rate: f64, rearm: bool, damp: bool, seq: Option<u64>, check: bool) -> PyResult<u64> {
        let seq = seq.unwrap_or_else(|| self.publisher.next_seq());
        let mut c = CommandMsg::velocity(seq, vx, vy, yaw_rate);
        if rearm {
            c = c.with_rearm();
        }
        if damp {
            c = c.with_damp();
        }
        if check {
            validate_command(&c, &CommandLimits::default()).map_err(|e| SettingsError::new_err(e.to_string()))?;
        }
        let n = self.publisher.send_command(&c).map_err(io_err)?;
        self.sent += 1;
        self.delivered += n as u64;
        Ok(seq)
    }

    /// Robot binaries (subscribers) attached to the service.
    fn receivers(&self) -> usize {
        self.publisher.receivers()
    }

    /// Counters (dict): sent, delivered (sum over sends of the receivers reached).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("sent", self.sent)?;
        d.set_item("delivered", self.delivered)?;
        Ok(d)
    }
}

/// An operator's view of the robot binary's status: `StatusLink(prefix="cassie")`.
/// `latest()` returns the newest status not read yet as a dict, or None: seq, t (s, the binary's
/// packet clock), mode ("running", "fallback", "damping"), reason (damping reason, "" if none),
/// command [vx, vy, yaw rate], packets, bad, watchdog, controller_ticks, qp_fallback,
/// commands_accepted, commands_rejected, latency_median_us, latency_p999_us, deadline_misses,
/// command_service, contacts [left, right], good, final (the binary's last status).
#[pyclass(module = "cassie_control", unsendable)]
pub struct StatusLink {
    subscriber: StatusSubscriber,
}

fn status_dict<'py>(py: Python<'py>, s: &StatusMsg) -> PyResult<Bound<'py, PyDict>> {
    use cassie_io::status::{FLAG_COMMAND_SERVICE, FLAG_CONTACT_LEFT, FLAG_CONTACT_RIGHT, FLAG_FINAL, FLAG_GOOD};
    let d = PyDict::new(py);
    d.set_item("seq", s.seq)?;
    d.set_item("t", s.t)?;
    d.set_item("mode", s.mode_name())?;
    d.set_item("reason", s.reason_name())?;
    d.set_item("command", s.command.to_vec())?;
    d.set_item("packets", s.packets)?;
    d.set_item("bad", s.bad)?;
    d.set_item("watchdog", s.watchdog)?;
    d.set_item("controller_ticks", s.controller_ticks)?;
    d.set_item("qp_fallback", s.qp_fallback)?;
    d.set_item("commands_accepted", s.commands_accepted)?;
    d.set_item("commands_rejected", s.commands_rejected)?;
    d.set_item("latency_median_us", s.latency_median_us)?;
    d.set_item("latency_p999_us", s.latency_p999_us)?;
    d.set_item("deadline_misses", s.deadline_misses)?;
    d.set_item("command_service", s.has(FLAG_COMMAND_SERVICE))?;
    d.set_item("contacts", vec![s.has(FLAG_CONTACT_LEFT), s.has(FLAG_CONTACT_RIGHT)])?;
    d.set_item("good", s.has(FLAG_GOOD))?;
    d.set_item("final", s.has(FLAG_FINAL))?;
    Ok(d)
}

#[pymethods]
impl StatusLink {
    #[new]
    #[pyo3(signature = (prefix="cassie"))]
    fn new(prefix: &str) -> PyResult<Self> {
        let subscriber = StatusSubscriber::new(&ShmSettings::with_prefix(prefix)).map_err(|e| SettingsError::new_err(e.to_string()))?;
        Ok(Self { subscriber })
    }

    /// The newest status not read yet (dict), or None. Never blocks.
    fn latest<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match self.subscriber.latest().map_err(io_err)? {
            Some(s) => Ok(Some(status_dict(py, &s)?)),
            None => Ok(None),
        }
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RobotLink>()?;
    m.add_class::<CommandLink>()?;
    m.add_class::<StatusLink>()?;
    Ok(())
}
