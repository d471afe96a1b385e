//! RTDE variable names and their official types (docs/protocols.md, RTDE §7).
//!
//! Clients such as ur_rtde decode data packages with their own built-in type table, so a
//! controller (or an emulator) must pack every variable with exactly these types.

use super::codec::DataType;

/// Int and double registers each way: `…_int_register_0` to `_47` (docs/protocols.md, RTDE §7).
pub const REGISTERS: usize = 48;

/// The type of output variable `name`, if the controller has it.
pub fn output_type(name: &str) -> Option<DataType> {
    use DataType::*;
    let t = match name {
        "timestamp"
        | "actual_execution_time"
        | "speed_scaling"
        | "target_speed_fraction"
        | "actual_momentum"
        | "actual_main_voltage"
        | "actual_robot_voltage"
        | "actual_robot_current"
        | "standard_analog_input0"
        | "standard_analog_input1"
        | "standard_analog_output0"
        | "standard_analog_output1"
        | "io_current"
        | "euromap67_24V_voltage"
        | "euromap67_24V_current"
        | "tool_analog_input0"
        | "tool_analog_input1"
        | "tool_output_current"
        | "tool_temperature"
        | "tcp_force_scalar"
        | "payload" => Double,
        "target_q"
        | "target_qd"
        | "target_qdd"
        | "target_current"
        | "target_moment"
        | "actual_q"
        | "actual_qd"
        | "actual_current"
        | "joint_control_output"
        | "actual_current_as_torque"
        | "actual_TCP_pose"
        | "tcp_offset"
        | "actual_TCP_speed"
        | "actual_TCP_force"
        | "target_TCP_pose"
        | "target_TCP_speed"
        | "joint_temperatures"
        | "actual_joint_voltage"
        | "payload_inertia"
        | "ft_raw_wrench"
        | "external_force_torque" => Vector6d,
        "actual_tool_accelerometer" | "elbow_position" | "elbow_velocity" | "payload_cog" => Vector3d,
        "actual_digital_input_bits" | "actual_digital_output_bits" => Uint64,
        "robot_mode" | "safety_mode" | "safety_status" | "tool_output_voltage" => Int32,
        "joint_mode" => Vector6Int32,
        "runtime_state"
        | "robot_status_bits"
        | "safety_status_bits"
        | "analog_io_types"
        | "euromap67_input_bits"
        | "euromap67_output_bits"
        | "tool_mode"
        | "tool_analog_input_types"
        | "output_bit_registers0_to_31"
        | "output_bit_registers32_to_63"
        | "input_bit_registers0_to_31"
        | "input_bit_registers32_to_63"
        | "script_control_line" => Uint32,
        "tool_output_mode" | "tool_digital_output0_mode" | "tool_digital_output1_mode" => Uint8,
        other => return register_type(other, &["output", "input"]),
    };
    Some(t)
}

/// The type of input variable `name`, if a client may write it.
pub fn input_type(name: &str) -> Option<DataType> {
    use DataType::*;
    let t = match name {
        "speed_slider_mask" | "input_bit_registers0_to_31" | "input_bit_registers32_to_63" => Uint32,
        "speed_slider_fraction" | "standard_analog_output_0" | "standard_analog_output_1" => Double,
        "standard_digital_output_mask"
        | "standard_digital_output"
        | "configurable_digital_output_mask"
        | "configurable_digital_output"
        | "tool_digital_output_mask"
        | "tool_digital_output"
        | "standard_analog_output_mask"
        | "standard_analog_output_type" => Uint8,
        "external_force_torque" => Vector6d,
        other => return register_type(other, &["input"]),
    };
    Some(t)
}

/// `{prefix}_int_register_N`, `{prefix}_double_register_N` (N in 0..48) and
/// `{prefix}_bit_register_N` (N in 64..128).
fn register_type(name: &str, prefixes: &[&str]) -> Option<DataType> {
    for prefix in prefixes {
        let Some(rest) = name.strip_prefix(prefix).and_then(|r| r.strip_prefix('_')) else { continue };
        let (t, index, range) = if let Some(n) = rest.strip_prefix("int_register_") {
            (DataType::Int32, n, 0..REGISTERS as u32)
        } else if let Some(n) = rest.strip_prefix("double_register_") {
            (DataType::Double, n, 0..REGISTERS as u32)
        } else if let Some(n) = rest.strip_prefix("bit_register_") {
            (DataType::Bool, n, 64..128)
        } else {
            continue;
        };
        // `024` or `+1` are not register names.
        if index.is_empty()
            || !index.bytes().all(|b| b.is_ascii_digit())
            || (index.len() > 1 && index.starts_with('0'))
        {
            return None;
        }
        return index.parse::<u32>().ok().filter(|i| range.contains(i)).map(|_| t);
    }
    None
}

/// A register's index from its name (`input_int_register_24` → 24).
pub fn register_index(name: &str) -> Option<usize> {
    name.rsplit('_').next()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn official_types_and_register_ranges() {
        assert_eq!(output_type("timestamp"), Some(DataType::Double));
        assert_eq!(output_type("actual_q"), Some(DataType::Vector6d));
        assert_eq!(output_type("joint_mode"), Some(DataType::Vector6Int32));
        assert_eq!(output_type("elbow_position"), Some(DataType::Vector3d));
        assert_eq!(output_type("actual_digital_input_bits"), Some(DataType::Uint64));
        assert_eq!(output_type("runtime_state"), Some(DataType::Uint32));
        assert_eq!(output_type("output_int_register_47"), Some(DataType::Int32));
        assert_eq!(output_type("input_double_register_24"), Some(DataType::Double));
        assert_eq!(output_type("output_int_register_48"), None);
        assert_eq!(output_type("output_int_register_024"), None);
        assert_eq!(output_type("output_bit_register_63"), None);
        assert_eq!(output_type("output_bit_register_64"), Some(DataType::Bool));
        assert_eq!(output_type("no_such_thing"), None);
        assert_eq!(input_type("input_int_register_24"), Some(DataType::Int32));
        assert_eq!(input_type("output_int_register_24"), None);
        assert_eq!(input_type("actual_q"), None);
        assert_eq!(register_index("input_double_register_30"), Some(30));
    }
}
