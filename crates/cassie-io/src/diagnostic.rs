//! Diagnostic codes named in the spec (§2.1). Agility's header defines more; the full list is not
//! in the spec, so [`crate::CassieOut::messages`] is passed through raw.

use crate::types::DiagnosticCode;

/// No message.
pub const EMPTY: DiagnosticCode = 0;
/// EtherCAT generic error (absent from DAIR's copy).
pub const ETHERCAT_GENERIC: DiagnosticCode = 10;
/// EtherCAT hot-connect error (absent from DAIR's copy).
pub const ETHERCAT_HOTCONNECT: DiagnosticCode = 11;
/// EtherCAT scan-bus error (absent from DAIR's copy).
pub const ETHERCAT_SCANBUS: DiagnosticCode = 411;
/// Agility's core clamped a command to `torqueLimit`.
pub const TORQUE_LIMIT_REACHED: DiagnosticCode = 630;
/// Agility's core engaged joint-limit protection.
pub const JOINT_LIMIT_REACHED: DiagnosticCode = 635;
/// Encoder fault.
pub const ENCODER_FAILURE: DiagnosticCode = 640;
/// Spring fault.
pub const SPRING_FAILURE: DiagnosticCode = 645;

/// Hip/knee not calibrated (codes 5–8).
pub fn is_not_calibrated(c: DiagnosticCode) -> bool {
    (5..=8).contains(&c)
}
/// A 200-series warning (battery, temperatures, radio/BMS/VectorNav data, VPE).
pub fn is_warning(c: DiagnosticCode) -> bool {
    (200..300).contains(&c)
}
/// A 600-series critical error.
pub fn is_critical(c: DiagnosticCode) -> bool {
    (600..700).contains(&c)
}
/// Medulla hang / CPU overload (700–704).
pub fn is_medulla_fault(c: DiagnosticCode) -> bool {
    (700..=704).contains(&c)
}
