//! Systems without joint coordinates: a free body runs with the natural-coordinate
//! formulations (its file then has no joint datasets), and a system whose every body
//! is welded to the ground, where nothing can move, is refused naming the joints.
use wingdyn::case::{Case, Plan};
use wingdyn::run::{Record, StopReason};

fn slider_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/slider-spring.toml"
    ))
    .expect("bundled case")
}

/// The slider-spring case with its rail joint replaced by `joint` (empty: none) and
/// the formulation `formulation`.
fn variant(joint: &str, formulation: &str) -> String {
    let text = slider_text();
    let (i, j) = (
        text.find("[[system.joints]]").expect("joint table"),
        text.find("[[system.springs]]").expect("spring table"),
    );
    let text = format!("{}{joint}{}", &text[..i], &text[j..]);
    text.replace(
        "formulation = { kind = \"joint-coordinates\" }",
        &format!("formulation = {{ kind = \"{formulation}\" }}"),
    )
}

fn run(text: &str) -> Vec<Record> {
    let case = Case::from_toml(text).expect("case");
    let plan = Plan::from_case(&case).expect("plan");
    let mut records: Vec<Record> = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut records);
    assert!(
        matches!(ended.stop, StopReason::Completed { .. }),
        "{}",
        ended.stop.describe()
    );
    records
}

/// Every force on the block (spring, damper, the 5 N push) acts along z through its
/// centre, so the free block moves exactly as the block on the prismatic rail along
/// z: the natural coordinates of the two runs agree at every output. Both
/// integrations hold 1e-9 relative on a 0.05 m motion; 1e-7 m leaves room for the
/// two formulations' different error paths, far below the 2.5 cm static deflection.
#[test]
fn a_free_body_moves_as_the_same_body_on_a_rail_along_its_load() {
    let rail = "[[system.joints]]\nname = \"rail\"\nkind = \"prismatic\"\nparent = \
                \"ground\"\nchild = \"block\"\npoint = \"centre\"\naxis = \"slide\"\n\n";
    let on_rail = run(&variant(rail, "joint-coordinates"));
    #[allow(unused_mut)]
    let mut pairs = vec![("index1", "{ kind = \"dopri5\", rtol = 1e-9, atol = 1e-11 }")];
    #[cfg(feature = "ida")]
    pairs.push(("index3", "{ kind = \"ida\", rtol = 1e-9, atol = 1e-11 }"));
    for (formulation, backend) in pairs {
        let text = variant("", formulation).replace(
            "backend = { kind = \"dopri5\", rtol = 1e-9, atol = 1e-11 }",
            &format!("backend = {backend}"),
        );
        let free = run(&text);
        assert_eq!(free.len(), on_rail.len(), "{formulation}");
        let worst = free
            .iter()
            .zip(&on_rail)
            .flat_map(|(a, b)| a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-7,
            "{formulation}: largest difference {worst:e} m"
        );
        // The push moved the block: the comparison is not of two resting states.
        let z_end = free.last().expect("records").q[2];
        assert!(z_end.abs() > 1e-3, "{formulation}: z = {z_end}");
    }
}

/// A body welded to the ground has natural coordinates but no freedom left: the
/// plan refuses it, naming the joints and why.
#[test]
fn a_system_where_every_body_is_welded_is_refused() {
    let weld = "[[system.joints]]\nname = \"weld\"\nkind = \"weld\"\nparent = \
                \"ground\"\nchild = \"block\"\npoint = \"centre\"\n\n";
    let case = Case::from_toml(&variant(weld, "index1")).expect("case");
    let Err(e) = Plan::from_case(&case) else {
        panic!("a welded-only system was planned");
    };
    let e = e.to_string();
    assert!(
        e.contains("system.joints") && e.contains("nothing moves"),
        "{e}"
    );
}
