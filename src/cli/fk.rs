//! `urmotion fk --model NAME`: JSON lines of joints in, FK and Jacobian out, one line each.

use std::io::{BufRead, Write};

use serde::Serialize;
use serde_json::Value;

use urmotion::kinematics::{Joints, forward_and_jacobian};
use urmotion::model::RobotModel;

/// One answer line.
#[derive(Debug, Serialize)]
struct FkAnswer {
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    jacobian: [[f64; 6]; 6],
}

/// Parses one input line as six finite joint angles.
fn parse_joints(line: &str) -> Result<Joints, String> {
    let value: Value = serde_json::from_str(line)
        .map_err(|e| format!("not JSON ({e}); expected [q1, q2, q3, q4, q5, q6] in radians"))?;
    let Value::Array(items) = value else {
        return Err(format!("expected a JSON array of 6 joint angles in radians, got {}", kind(&value)));
    };
    if items.len() != 6 {
        return Err(format!("expected 6 joint angles, got {}", items.len()));
    }
    let mut q = Joints::zeros();
    for (i, item) in items.iter().enumerate() {
        match item.as_f64() {
            Some(x) if x.is_finite() => q[i] = x,
            _ => {
                return Err(format!(
                    "joint {} is {}, expected a finite number of radians",
                    i + 1,
                    kind(item)
                ));
            }
        }
    }
    Ok(q)
}

fn kind(value: &Value) -> String {
    match value {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

fn answer(model: &RobotModel, q: &Joints) -> FkAnswer {
    let (pose, j) = forward_and_jacobian(model, q);
    let r = pose.rotation.matrix();
    FkAnswer {
        position: pose.position.into(),
        rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|k| r[(i, k)])),
        jacobian: [0, 1, 2, 3, 4, 5].map(|i| [0, 1, 2, 3, 4, 5].map(|k| j[(i, k)])),
    }
}

/// Answers every line of `input`; returns how many lines failed.
pub(crate) fn run(model: &RobotModel, input: impl BufRead, mut output: impl Write) -> std::io::Result<usize> {
    let mut failed = 0;
    for line in input.lines() {
        let line = line?;
        let text = match parse_joints(&line) {
            Ok(q) => serde_json::to_string(&answer(model, &q)),
            Err(error) => {
                failed += 1;
                serde_json::to_string(&serde_json::json!({ "error": error }))
            }
        }
        .map_err(std::io::Error::other)?;
        writeln!(output, "{text}")?;
        output.flush()?;
    }
    Ok(failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_and_bad_lines_are_each_answered() {
        let input = "[0,0,0,0,0,0]\n[1,2,3]\n\n[0,0,0,0,0,\"a\"]\n{}\n[0, -1.5707963267948966, 0, 0, 0, 0]\n";
        let mut out = Vec::new();
        let failed = run(&RobotModel::ur10(), input.as_bytes(), &mut out).unwrap();
        let lines: Vec<Value> =
            String::from_utf8(out).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(lines.len(), 6);
        assert_eq!(failed, 4);
        assert_eq!(lines[0]["position"][0].as_f64().unwrap(), -1.1843);
        assert!(lines[1]["error"].as_str().unwrap().contains("got 3"));
        assert!(lines[2]["error"].as_str().unwrap().contains("not JSON"));
        assert!(lines[3]["error"].as_str().unwrap().contains("joint 6"));
        assert!(lines[4]["error"].as_str().unwrap().contains("an object"));
        assert_eq!(lines[5]["jacobian"].as_array().unwrap().len(), 6);
    }
}
