//! The request/reply mapping of the node's services on DDS (the parameter `service_mapping`):
//! the action's `send_goal` / `cancel_goal` / `get_result` and the six `rcl_interfaces`
//! parameter services. A ROS 2 service is a request topic and a reply topic, and the RMWs pair a
//! reply with its request differently:
//!
//! - `fastdds` (rmw_fastrtps_cpp, ROS 2's default; ros2-client's `ServiceMapping::Enhanced`, the
//!   Enhanced mapping of OMG DDS-RPC 1.0, 7.2.4): the sample is the bare request; the request's
//!   id is the DDS sample identity (writer GUID, sequence number) and the reply names it in the
//!   `PID_RELATED_SAMPLE_IDENTITY` inline QoS;
//! - `cyclonedds` (rmw_cyclonedds_cpp, the RMW of Unitree's `unitree_ros2`; ros2-client's
//!   `ServiceMapping::Cyclone`): every request and reply sample starts with rmw_cyclonedds's
//!   `cdds_request_header_t { uint64 guid; int64 seq; }` (the client's writer id and its request
//!   number, CDR-encoded before the request's own fields), and the reply repeats the request's
//!   header: the client keeps the replies whose `guid` is its own.
//!
//! Both mappings use the same topics and types, so one node serves one of them: a request in
//! the other layout is misread (docs/ros.md, "Cyclone DDS clients").
use ros2_client::ServiceMapping;

/// The parameter value of rmw_fastrtps_cpp's mapping (the default).
pub const FASTDDS: &str = "fastdds";
/// The parameter value of rmw_cyclonedds_cpp's mapping.
pub const CYCLONEDDS: &str = "cyclonedds";

/// The mapping a `service_mapping` value names; the error lists the accepted values.
pub fn parse(value: &str) -> Result<ServiceMapping, String> {
    match value {
        FASTDDS => Ok(ServiceMapping::Enhanced),
        CYCLONEDDS => Ok(ServiceMapping::Cyclone),
        o => Err(format!(
            "{o:?} is not {FASTDDS} (rmw_fastrtps_cpp clients) or {CYCLONEDDS} (rmw_cyclonedds_cpp clients)"
        )),
    }
}

/// The `service_mapping` value of a mapping (ros2-client's `Basic`, which no ROS 2 RMW uses by
/// default, is not offered).
pub fn name(m: ServiceMapping) -> &'static str {
    match m {
        ServiceMapping::Cyclone => CYCLONEDDS,
        _ => FASTDDS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_and_others_are_refused() {
        for v in [FASTDDS, CYCLONEDDS] {
            assert_eq!(name(parse(v).unwrap()), v);
        }
        assert_eq!(parse("cyclonedds"), Ok(ServiceMapping::Cyclone));
        let e = parse("cyclone").unwrap_err();
        assert!(e.contains("\"cyclone\" is not fastdds"), "{e}");
    }
}
