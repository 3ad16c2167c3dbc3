use ngdf::io::Artifact;
use ngdf::grasps::table::GraspTable;
use nalgebra::Point3;
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let t = GraspTable::load(&args[1])?;
    let radius: f64 = args[2].parse()?;
    let height: f64 = args[3].parse()?;
    let (mut handle, mut rim, mut other) = (0, 0, 0);
    for r in t.records.iter().filter(|r| r.positive_filtered()) {
        let c = r.pose * Point3::new(0.0, 0.0, 0.1034);
        let rad = c.x.hypot(c.y);
        if rad > radius + 0.003 && c.x > 0.0 { handle += 1 } else if c.z > height - 0.02 { rim += 1 } else { other += 1 }
    }
    println!("filtered positives: handle {handle}, rim {rim}, other {other}");
    Ok(())
}
