//! The stock ROS 2 interfaces behind the endpoints every rigsim node has through its ROS
//! client library — `/rosout`, `/parameter_events`, `/clock` and the six parameter
//! services — and their type hashes, so that those endpoints announce them as a Jazzy
//! node's do.
//!
//! The definitions hold the fields only (Jazzy's `rcl_interfaces`, `service_msgs`,
//! `rosgraph_msgs`): constants, defaults and comments are not part of a type hash.

use super::type_hash::{TypeHashError, service_type_hash, type_hash};
use super::{CLOCK_MSG, TIME_MSG};
use std::collections::HashMap;

const LOG: &str = "builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\n\
                   string file\nstring function\nuint32 line\n";
const PARAMETER_EVENT: &str = "builtin_interfaces/Time stamp\nstring node\n\
                               Parameter[] new_parameters\nParameter[] changed_parameters\n\
                               Parameter[] deleted_parameters\n";
const PARAMETER: &str = "string name\nParameterValue value\n";
const PARAMETER_VALUE: &str = "uint8 type\nbool bool_value\nint64 integer_value\n\
                               float64 double_value\nstring string_value\n\
                               byte[] byte_array_value\nbool[] bool_array_value\n\
                               int64[] integer_array_value\nfloat64[] double_array_value\n\
                               string[] string_array_value\n";
const PARAMETER_DESCRIPTOR: &str = "string name\nuint8 type\nstring description\n\
                                    string additional_constraints\nbool read_only\n\
                                    bool dynamic_typing\n\
                                    FloatingPointRange[<=1] floating_point_range\n\
                                    IntegerRange[<=1] integer_range\n";
const FLOATING_POINT_RANGE: &str = "float64 from_value\nfloat64 to_value\nfloat64 step\n";
const INTEGER_RANGE: &str = "int64 from_value\nint64 to_value\nuint64 step\n";
const SET_PARAMETERS_RESULT: &str = "bool successful\nstring reason\n";
const LIST_PARAMETERS_RESULT: &str = "string[] names\nstring[] prefixes\n";
const SERVICE_EVENT_INFO: &str = "uint8 event_type\nbuiltin_interfaces/Time stamp\n\
                                  char[16] client_gid\nint64 sequence_number\n";

/// The parameter services, (`pkg/srv/Type`, request `---` response).
const PARAMETER_SERVICES: &[(&str, &str)] = &[
    (
        "rcl_interfaces/srv/GetParameters",
        "string[] names\n---\nParameterValue[] values\n",
    ),
    (
        "rcl_interfaces/srv/GetParameterTypes",
        "string[] names\n---\nuint8[] types\n",
    ),
    (
        "rcl_interfaces/srv/SetParameters",
        "Parameter[] parameters\n---\nSetParametersResult[] results\n",
    ),
    (
        "rcl_interfaces/srv/SetParametersAtomically",
        "Parameter[] parameters\n---\nSetParametersResult result\n",
    ),
    (
        "rcl_interfaces/srv/ListParameters",
        "string[] prefixes\nuint64 depth\n---\nListParametersResult result\n",
    ),
    (
        "rcl_interfaces/srv/DescribeParameters",
        "string[] names\n---\nParameterDescriptor[] descriptors\n",
    ),
];

/// Every type the definitions above use.
const DEPENDENCIES: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", TIME_MSG),
    ("rcl_interfaces/Parameter", PARAMETER),
    ("rcl_interfaces/ParameterValue", PARAMETER_VALUE),
    ("rcl_interfaces/ParameterDescriptor", PARAMETER_DESCRIPTOR),
    ("rcl_interfaces/FloatingPointRange", FLOATING_POINT_RANGE),
    ("rcl_interfaces/IntegerRange", INTEGER_RANGE),
    ("rcl_interfaces/SetParametersResult", SET_PARAMETERS_RESULT),
    (
        "rcl_interfaces/ListParametersResult",
        LIST_PARAMETERS_RESULT,
    ),
    ("service_msgs/ServiceEventInfo", SERVICE_EVENT_INFO),
];

/// The type hash of each stock type a node's own endpoints use, by `pkg/msg/Type`; a
/// service's by `pkg/srv/Type` and its messages' by `pkg/srv/Type_Request` and
/// `pkg/srv/Type_Response`.
pub fn endpoint_type_hashes() -> Result<HashMap<String, String>, TypeHashError> {
    let mut out = HashMap::new();
    for (name, def) in [
        ("rcl_interfaces/msg/Log", LOG),
        ("rcl_interfaces/msg/ParameterEvent", PARAMETER_EVENT),
        ("rosgraph_msgs/msg/Clock", CLOCK_MSG),
    ] {
        out.insert(name.to_string(), type_hash(name, def, DEPENDENCIES)?);
    }
    for (name, def) in PARAMETER_SERVICES {
        let h = service_type_hash(name, def, DEPENDENCIES)?;
        out.insert(name.to_string(), h.service);
        out.insert(format!("{name}_Request"), h.request);
        out.insert(format!("{name}_Response"), h.response);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_endpoint_type_has_a_hash() {
        let h = endpoint_type_hashes().expect("the definitions are complete");
        assert_eq!(h.len(), 3 + 3 * PARAMETER_SERVICES.len());
        // a service's messages are hashed as messages of that name; the service itself
        // differs from both
        let (rq, rs) = ("string[] names\n", "ParameterValue[] values\n");
        let get = &h["rcl_interfaces/srv/GetParameters"];
        for (name, def) in [
            ("rcl_interfaces/srv/GetParameters_Request", rq),
            ("rcl_interfaces/srv/GetParameters_Response", rs),
        ] {
            let m = type_hash(name, def, DEPENDENCIES).expect("valid");
            assert_eq!(h[name], m);
            assert_ne!(get, &m);
        }
        // the services differ from each other
        let mut all: Vec<&String> = h.values().collect();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), h.len());
    }
}
