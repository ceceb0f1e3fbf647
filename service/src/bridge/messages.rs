//! The MAVLink messages of the camera protocol's tracking part, built from
//! the bridge's state, and the checks of the commands' parameters.

use ibri_proto::{Rect, TrackStatus, TrackUpdate};
use mavlink::dialects::common::{
    CameraCapFlags, CameraTrackingMode, CameraTrackingStatusFlags, CameraTrackingTargetData,
    MavAutopilot, MavMessage, MavModeFlag, MavResult, MavSeverity, MavState, MavType,
    CAMERA_INFORMATION_DATA, CAMERA_TRACKING_IMAGE_STATUS_DATA, COMMAND_ACK_DATA,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, STATUSTEXT_DATA,
};
use mavlink::MavHeader;

/// Message ids the commands name.
pub const CAMERA_INFORMATION_ID: u32 = 259;
pub const TRACKING_IMAGE_STATUS_ID: u32 = 275;

/// The bridge's MAVLink address: the vehicle's system id and a camera
/// component id (MAV_COMP_ID_CAMERA is 100).
#[derive(Debug, Clone, Copy)]
pub struct Identity {
    pub system: u8,
    pub component: u8,
}

/// What the ground station asked to track, and how status reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackingMode {
    Rectangle,
    Point,
}

/// What a status message says.
#[derive(Debug, Clone, Copy)]
pub enum Report<'a> {
    /// Nothing tracked (stopped).
    Idle,
    /// Tracking asked for, but the daemon cannot be reached or lost it.
    Error,
    /// The target's newest update, if one came.
    Following(Option<&'a TrackUpdate>),
}

pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_CAMERA,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn text<const N: usize>(s: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let bytes = s.as_bytes();
    let n = bytes.len().min(N);
    out[..n].copy_from_slice(&bytes[..n]);
    out
}

pub fn camera_information() -> MavMessage {
    MavMessage::CAMERA_INFORMATION(CAMERA_INFORMATION_DATA {
        time_boot_ms: (ibri_proto::clock::monotonic_ns() / 1_000_000) as u32,
        vendor_name: text("ibri"),
        model_name: text("IBRI tracker"),
        firmware_version: 0,
        focal_length: f32::NAN,
        sensor_size_h: f32::NAN,
        sensor_size_v: f32::NAN,
        resolution_h: 0,
        resolution_v: 0,
        lens_id: 0,
        flags: CameraCapFlags::CAMERA_CAP_FLAGS_HAS_TRACKING_POINT
            | CameraCapFlags::CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE,
        cam_definition_version: 0,
        cam_definition_uri: "".into(),
        ..Default::default()
    })
}

/// A refusal's reason (at most 50 characters reach the ground station).
pub fn status_text(reason: &str) -> MavMessage {
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_ERROR,
        text: reason.into(),
        ..Default::default()
    })
}

pub fn ack(cmd: &COMMAND_LONG_DATA, result: MavResult, from: MavHeader) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: cmd.command,
        result,
        target_system: from.system_id as u8,
        target_component: from.component_id,
        ..Default::default()
    })
}

fn fraction(v: f32) -> bool {
    v.is_finite() && (0.0..=1.0).contains(&v)
}

/// `MAV_CMD_CAMERA_TRACK_RECTANGLE`'s corners as a box in fractions of
/// the frame, or why they are not one.
pub fn rectangle(x0: f32, y0: f32, x1: f32, y1: f32) -> Result<Rect, String> {
    if ![x0, y0, x1, y1].into_iter().all(fraction) {
        return Err("rectangle corners must lie within 0..1".into());
    }
    if x1 <= x0 || y1 <= y0 {
        return Err("rectangle: bottom right must lie below right of top left".into());
    }
    Ok(Rect {
        x: x0 as f64,
        y: y0 as f64,
        width: (x1 - x0) as f64,
        height: (y1 - y0) as f64,
    })
}

/// `MAV_CMD_CAMERA_TRACK_POINT`'s point and radius (fractions of the
/// frame's width) as the square box around the point, in fractions of the
/// width for both sides (squared up in pixels once the frame's size is
/// known), clipped to the frame.
pub fn point(x: f32, y: f32, radius: f32) -> Result<Rect, String> {
    if ![x, y, radius].into_iter().all(fraction) {
        return Err("point and radius must lie within 0..1".into());
    }
    if radius <= 0.0 {
        return Err("point radius must be above 0".into());
    }
    let (x, y, r) = (x as f64, y as f64, radius as f64);
    let (left, top) = ((x - r).max(0.0), (y - r).max(0.0));
    let (right, bottom) = ((x + r).min(1.0), (y + r).min(1.0));
    Ok(Rect {
        x: left,
        y: top,
        width: right - left,
        height: bottom - top,
    })
}

/// `CAMERA_TRACKING_IMAGE_STATUS` for a report: active with the box while
/// the daemon tracks the target (also while uncertain), idle once it is
/// lost or stopped, an error while the camera's frames or the daemon are
/// missing; fields the state does not give are NaN.
pub fn tracking_status(report: Report<'_>, mode: TrackingMode) -> MavMessage {
    use CameraTrackingStatusFlags as S;
    let (status, placed) = match report {
        Report::Idle => (S::CAMERA_TRACKING_STATUS_FLAGS_IDLE, None),
        Report::Error => (S::CAMERA_TRACKING_STATUS_FLAGS_ERROR, None),
        Report::Following(None) => (S::CAMERA_TRACKING_STATUS_FLAGS_ACTIVE, None),
        Report::Following(Some(u)) => match u.status() {
            TrackStatus::Tracking | TrackStatus::Uncertain => (
                S::CAMERA_TRACKING_STATUS_FLAGS_ACTIVE,
                (u.frame_width > 0 && u.frame_height > 0).then_some((
                    u.rect,
                    u.frame_width as f64,
                    u.frame_height as f64,
                )),
            ),
            TrackStatus::Starting => (S::CAMERA_TRACKING_STATUS_FLAGS_ACTIVE, None),
            TrackStatus::SourceLost => (S::CAMERA_TRACKING_STATUS_FLAGS_ERROR, None),
            TrackStatus::Lost | TrackStatus::Stopped => {
                (S::CAMERA_TRACKING_STATUS_FLAGS_IDLE, None)
            }
        },
    };
    let nan = f32::NAN;
    let mut m = CAMERA_TRACKING_IMAGE_STATUS_DATA {
        tracking_status: status,
        tracking_mode: match mode {
            TrackingMode::Rectangle => CameraTrackingMode::CAMERA_TRACKING_MODE_RECTANGLE,
            TrackingMode::Point => CameraTrackingMode::CAMERA_TRACKING_MODE_POINT,
        },
        target_data: CameraTrackingTargetData::CAMERA_TRACKING_TARGET_DATA_IN_STATUS,
        point_x: nan,
        point_y: nan,
        radius: nan,
        rec_top_x: nan,
        rec_top_y: nan,
        rec_bottom_x: nan,
        rec_bottom_y: nan,
        ..Default::default()
    };
    if let Some((r, w, h)) = placed {
        // Clipped to the frame: a box partly outside still reads 0..1.
        let fx = |v: f64| (v / w).clamp(0.0, 1.0) as f32;
        let fy = |v: f64| (v / h).clamp(0.0, 1.0) as f32;
        m.rec_top_x = fx(r.x);
        m.rec_top_y = fy(r.y);
        m.rec_bottom_x = fx(r.x + r.width);
        m.rec_bottom_y = fy(r.y + r.height);
        let [cx, cy] = r.centre();
        m.point_x = fx(cx);
        m.point_y = fy(cy);
        m.radius = (r.width.max(r.height) / 2.0 / w) as f32;
    }
    MavMessage::CAMERA_TRACKING_IMAGE_STATUS(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangles_must_lie_within_the_frame_and_have_a_size() {
        let r = rectangle(0.25, 0.5, 0.75, 1.0).unwrap();
        assert_eq!((r.x, r.y, r.width, r.height), (0.25, 0.5, 0.5, 0.5));
        assert!(rectangle(-0.1, 0.0, 0.5, 0.5).is_err());
        assert!(rectangle(0.0, 0.0, 1.5, 0.5).is_err());
        assert!(rectangle(0.5, 0.0, 0.5, 0.5).is_err(), "zero width");
        assert!(rectangle(0.5, 0.5, 0.4, 0.6).is_err(), "corners swapped");
        assert!(rectangle(f32::NAN, 0.0, 0.5, 0.5).is_err());
    }

    #[test]
    fn a_point_becomes_the_box_around_it_clipped_to_the_frame() {
        let r = point(0.5, 0.5, 0.1).unwrap();
        assert!((r.x - 0.4).abs() < 1e-6 && (r.width - 0.2).abs() < 1e-6);
        let edge = point(0.05, 0.5, 0.1).unwrap();
        assert_eq!(edge.x, 0.0);
        assert!((edge.width - 0.15).abs() < 1e-6);
        assert!(point(0.5, 0.5, 0.0).is_err());
        assert!(point(1.2, 0.5, 0.1).is_err());
    }

    fn status(report: Report<'_>, mode: TrackingMode) -> CAMERA_TRACKING_IMAGE_STATUS_DATA {
        match tracking_status(report, mode) {
            MavMessage::CAMERA_TRACKING_IMAGE_STATUS(m) => m,
            other => panic!("not a tracking status: {other:?}"),
        }
    }

    #[test]
    fn status_is_active_with_the_box_while_tracking_and_idle_once_lost() {
        use CameraTrackingStatusFlags as S;
        let mut u = TrackUpdate {
            rect: Rect {
                x: 160.0,
                y: 120.0,
                width: 32.0,
                height: 24.0,
            },
            status_code: TrackStatus::Tracking as u32,
            frame_width: 640,
            frame_height: 480,
            ..TrackUpdate::default()
        };
        let m = status(Report::Following(Some(&u)), TrackingMode::Rectangle);
        assert_eq!(m.tracking_status, S::CAMERA_TRACKING_STATUS_FLAGS_ACTIVE);
        assert_eq!((m.rec_top_x, m.rec_top_y), (0.25, 0.25));
        assert_eq!((m.rec_bottom_x, m.rec_bottom_y), (0.3, 0.3));
        // Without the frame's size the box cannot be given in fractions.
        let unsized_update = TrackUpdate {
            frame_width: 0,
            frame_height: 0,
            ..u
        };
        let m = status(
            Report::Following(Some(&unsized_update)),
            TrackingMode::Rectangle,
        );
        assert_eq!(m.tracking_status, S::CAMERA_TRACKING_STATUS_FLAGS_ACTIVE);
        assert!(m.rec_top_x.is_nan() && m.point_x.is_nan());
        u.status_code = TrackStatus::Lost as u32;
        let m = status(Report::Following(Some(&u)), TrackingMode::Rectangle);
        assert_eq!(m.tracking_status, S::CAMERA_TRACKING_STATUS_FLAGS_IDLE);
        assert!(m.rec_top_x.is_nan() && m.point_x.is_nan());
        u.status_code = TrackStatus::SourceLost as u32;
        let m = status(Report::Following(Some(&u)), TrackingMode::Point);
        assert_eq!(m.tracking_status, S::CAMERA_TRACKING_STATUS_FLAGS_ERROR);
        assert_eq!(
            m.tracking_mode,
            CameraTrackingMode::CAMERA_TRACKING_MODE_POINT
        );
        let m = status(Report::Error, TrackingMode::Rectangle);
        assert_eq!(m.tracking_status, S::CAMERA_TRACKING_STATUS_FLAGS_ERROR);
        assert!(m.radius.is_nan());
    }
}
