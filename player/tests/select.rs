//! The node selection ([`octasplat_player::select`]) as a pure function, with no GPU
//! adapter at all (no wgpu instance is created here): budgets, culling, replacement
//! only by whole resident families, screen-space error order, a deep tree, node
//! tables from a file, the `--level` policy (a whole cut, damaged nodes, the
//! `--vram` check), and `octaplay --dump-selection`.

use glam::Vec3;
use octasplat_player::Camera;
use octasplat_player::render::{aabb_in_frustum, frustum_planes};
use octasplat_player::select::{
    Budgets, Policy, SelectCamera, SelectNode, Selection, SelectionDump, intact_cut, level_cut,
    level_fit, node_table, select, select_converged, select_converged_policy, select_cut_into,
    select_policy_into,
};
use octasplat_testkit::write_flat_tree;
use std::path::Path;
use std::process::Command;

const SPLATS: u32 = 100;

/// A quadtree over [0, 16]² (z in [0, 0.1]) with `levels` levels below the root,
/// in breadth-first order (children contiguous); each node has `SPLATS` splats and
/// a geometric error of 0.01 × 2^level.
fn quadtree(levels: u8) -> Vec<SelectNode> {
    let mut nodes = Vec::new();
    let mut boxes = Vec::new();
    let push =
        |nodes: &mut Vec<SelectNode>, boxes: &mut Vec<([f32; 3], [f32; 3])>, lo, hi, level| {
            nodes.push(SelectNode {
                level,
                bounds_min: lo,
                bounds_max: hi,
                geometric_error: 0.01 * f32::from(1u16 << level),
                splat_count: SPLATS,
                first_child: 0,
                child_count: 0,
                bytes: u64::from(SPLATS) * 56,
            });
            boxes.push((lo, hi));
        };
    push(
        &mut nodes,
        &mut boxes,
        [0.0, 0.0, 0.0],
        [16.0, 16.0, 0.1],
        levels,
    );
    let mut i = 0;
    while i < nodes.len() {
        let level = nodes[i].level;
        if level > 0 {
            let (lo, hi) = boxes[i];
            let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
            nodes[i].first_child = nodes.len() as u32;
            nodes[i].child_count = 4;
            for q in 0..4 {
                let (x0, x1) = if q & 1 == 0 {
                    (lo[0], mid[0])
                } else {
                    (mid[0], hi[0])
                };
                let (y0, y1) = if q & 2 == 0 {
                    (lo[1], mid[1])
                } else {
                    (mid[1], hi[1])
                };
                push(
                    &mut nodes,
                    &mut boxes,
                    [x0, y0, lo[2]],
                    [x1, y1, hi[2]],
                    level - 1,
                );
            }
        }
        i += 1;
    }
    nodes
}

fn bounds(nodes: &[SelectNode]) -> (Vec3, Vec3) {
    (nodes[0].bounds_min.into(), nodes[0].bounds_max.into())
}

/// Looking down at (`x`, `y`, 0) from `height` above it.
fn view(nodes: &[SelectNode], x: f32, y: f32, height: f32) -> SelectCamera {
    let cam = Camera {
        eye: Vec3::new(x, y, height),
        target: Vec3::new(x, y, 0.0),
        up: Vec3::Y,
        fov_y_deg: 40.0,
    };
    SelectCamera::new(&cam, 1.0, 600, bounds(nodes))
}

fn roomy() -> Budgets {
    Budgets {
        splats: u64::MAX / 4,
        bytes: u64::MAX / 4,
        node_overhead: 4096,
        sse_px: 1.5,
    }
}

fn all(n: usize) -> Vec<bool> {
    vec![true; n]
}

fn parents(nodes: &[SelectNode]) -> Vec<Option<usize>> {
    let mut p = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n.children() {
            p[c] = Some(i);
        }
    }
    p
}

/// The projected error of node `n` for `cam` (the rule of the module docs).
fn sse(cam: &SelectCamera, n: &SelectNode) -> f32 {
    let eye = Vec3::from(cam.eye);
    let d = (Vec3::from(n.bounds_min) - eye)
        .max(eye - Vec3::from(n.bounds_max))
        .max(Vec3::ZERO)
        .length();
    let k = cam.height_px as f32 / (2.0 * (cam.fov_y_deg.to_radians() * 0.5).tan());
    if d <= 0.0 {
        f32::INFINITY
    } else {
        n.geometric_error * k / d
    }
}

fn visible(cam: &SelectCamera, n: &SelectNode) -> bool {
    let planes = frustum_planes(&glam::Mat4::from_cols_array(&cam.view_proj));
    aabb_in_frustum(&planes, n.bounds_min.into(), n.bounds_max.into())
}

/// No drawn node is an ancestor of another drawn node, and nothing drawn twice.
fn assert_cut(nodes: &[SelectNode], sel: &Selection) {
    let p = parents(nodes);
    let mut drawn = vec![false; nodes.len()];
    for &i in &sel.draw {
        assert!(!drawn[i as usize], "node {i} drawn twice");
        drawn[i as usize] = true;
    }
    for &i in &sel.draw {
        let mut a = p[i as usize];
        while let Some(j) = a {
            assert!(!drawn[j], "node {i} drawn with its ancestor {j}");
            a = p[j];
        }
    }
}

#[test]
fn refines_while_the_error_projects_above_the_threshold() {
    let nodes = quadtree(4);
    let cam = view(&nodes, 8.0, 8.0, 12.0);
    let b = roomy();
    let sel = select(&nodes, &cam, &b, &all(nodes.len()), &[]);
    assert!(sel.wanted.is_empty());
    assert!(sel.draw.len() > 1, "refined: {:?}", sel.draw);
    assert_cut(&nodes, &sel);
    for &i in &sel.draw {
        let n = &nodes[i as usize];
        assert!(
            n.child_count == 0 || sse(&cam, n) <= b.sse_px,
            "node {i} should be refined"
        );
    }
    // Every node refined (an ancestor of a drawn node) projects above the threshold.
    let p = parents(&nodes);
    for &i in &sel.draw {
        let mut a = p[i as usize];
        while let Some(j) = a {
            assert!(
                sse(&cam, &nodes[j]) > b.sse_px,
                "node {j} refined below the threshold"
            );
            a = p[j];
        }
    }
    // A larger threshold draws fewer nodes; a huge one the root alone.
    let at_sse = |sse_px| {
        select(
            &nodes,
            &cam,
            &Budgets { sse_px, ..b },
            &all(nodes.len()),
            &[],
        )
    };
    let coarse = at_sse(4.0);
    assert!(coarse.draw.len() < sel.draw.len());
    let root = at_sse(1e9);
    assert_eq!(root.draw, [0]);
    assert_eq!(sel.drawn_splats, sel.draw.len() as u64 * u64::from(SPLATS));
}

#[test]
fn splat_budget_is_respected() {
    let nodes = quadtree(4);
    let cam = view(&nodes, 8.0, 8.0, 12.0);
    let unlimited = select(&nodes, &cam, &roomy(), &all(nodes.len()), &[]);
    let mut last = 0;
    for budget in [100, 350, 700, 1600, 3000, 10_000] {
        let b = Budgets {
            splats: budget,
            ..roomy()
        };
        let sel = select(&nodes, &cam, &b, &all(nodes.len()), &[]);
        assert!(
            sel.drawn_splats <= budget,
            "{} > {budget}",
            sel.drawn_splats
        );
        assert!(sel.drawn_splats >= last, "a larger budget draws no fewer");
        assert!(sel.draw.len() <= unlimited.draw.len());
        assert_cut(&nodes, &sel);
        last = sel.drawn_splats;
    }
    // The root is drawn even when it alone exceeds the budget.
    let sel = select(
        &nodes,
        &cam,
        &Budgets {
            splats: 1,
            ..roomy()
        },
        &all(nodes.len()),
        &[],
    );
    assert_eq!(sel.draw, [0]);
    // While children load the parent is drawn, so their cost is the larger of the two.
    let mut resident = vec![false; nodes.len()];
    resident[0] = true;
    let sel = select(
        &nodes,
        &cam,
        &Budgets {
            splats: 399,
            ..roomy()
        },
        &resident,
        &[],
    );
    assert_eq!(sel.draw, [0]);
    assert!(
        sel.wanted.is_empty(),
        "four children of 100 do not fit 399 splats"
    );
    let sel = select(
        &nodes,
        &cam,
        &Budgets {
            splats: 400,
            ..roomy()
        },
        &resident,
        &[],
    );
    assert_eq!(sel.wanted.len(), 4);
}

#[test]
fn byte_budget_is_respected_with_the_per_node_overhead() {
    let nodes = quadtree(4);
    let cam = view(&nodes, 8.0, 8.0, 12.0);
    let per_node = nodes[0].bytes + 4096;
    for n in [1, 4, 5, 9, 21, 40, 100] {
        let b = Budgets {
            bytes: per_node * n,
            ..roomy()
        };
        let sel = select(&nodes, &cam, &b, &all(nodes.len()), &[]);
        assert!(sel.working_set_bytes <= b.bytes.max(per_node), "{n} nodes");
        // Drawn nodes and their ancestors are all charged.
        assert!(sel.draw.len() as u64 <= n.max(1));
        assert_cut(&nodes, &sel);
    }
    // The overhead counts: with the same bytes and a larger overhead, fewer nodes.
    let b = Budgets {
        bytes: per_node * 21,
        ..roomy()
    };
    let cheap = select(&nodes, &cam, &b, &all(nodes.len()), &[]);
    let dear = select(
        &nodes,
        &cam,
        &Budgets {
            node_overhead: 4096 + nodes[0].bytes,
            ..b
        },
        &all(nodes.len()),
        &[],
    );
    assert!(
        dear.draw.len() < cheap.draw.len(),
        "{} vs {}",
        dear.draw.len(),
        cheap.draw.len()
    );
    assert_eq!(cheap.working_set_bytes, 21 * per_node);
}

#[test]
fn nodes_outside_the_frustum_are_neither_drawn_nor_wanted() {
    let nodes = quadtree(4);
    // Close above one corner: most of the tree is out of view.
    let cam = view(&nodes, 1.0, 1.0, 2.0);
    let sel = select(&nodes, &cam, &roomy(), &all(nodes.len()), &[]);
    assert!(sel.culled_nodes > 0);
    for &i in &sel.draw {
        assert!(
            visible(&cam, &nodes[i as usize]),
            "node {i} drawn outside the view"
        );
    }
    assert!(sel.draw.iter().any(|&i| nodes[i as usize].level == 0));
    // With only the root resident, the wanted children are the visible ones, and
    // level by level the nodes wanted are all visible.
    let (resident, conv, _) = select_converged(&nodes, &cam, &roomy());
    assert_eq!(conv.draw, sel.draw);
    for (i, r) in resident.iter().enumerate() {
        if *r {
            assert!(visible(&cam, &nodes[i]), "node {i} loaded outside the view");
        }
    }
    assert!(resident.iter().filter(|r| !**r).count() > nodes.len() / 2);
    // The root itself outside the view: nothing drawn or wanted.
    let behind = Camera {
        eye: Vec3::new(8.0, 8.0, -5.0),
        target: Vec3::new(8.0, 8.0, -10.0),
        up: Vec3::Y,
        fov_y_deg: 40.0,
    };
    let cam = SelectCamera::new(&behind, 1.0, 600, bounds(&nodes));
    for resident in [vec![false; nodes.len()], all(nodes.len())] {
        let sel = select(&nodes, &cam, &roomy(), &resident, &[]);
        assert!(sel.draw.is_empty() && sel.wanted.is_empty());
        assert_eq!(sel.culled_nodes, 1);
    }
}

#[test]
fn children_replace_a_parent_only_when_all_are_resident() {
    let nodes = quadtree(2);
    let cam = view(&nodes, 8.0, 8.0, 3.0);
    let kids: Vec<usize> = nodes[0].children().collect();
    assert!(kids.iter().all(|&c| visible(&cam, &nodes[c])));
    // Nothing resident: the root is wanted.
    let sel = select(&nodes, &cam, &roomy(), &[], &[]);
    assert!(sel.draw.is_empty());
    assert_eq!(sel.wanted.len(), 1);
    assert_eq!(sel.wanted[0].node, 0);
    // The root and three of its four children: the root is drawn, the fourth wanted.
    for missing in kids.clone() {
        let mut resident = vec![false; nodes.len()];
        resident[0] = true;
        for &c in &kids {
            resident[c] = c != missing;
        }
        let sel = select(&nodes, &cam, &roomy(), &resident, &[]);
        assert_eq!(sel.draw, [0], "child {missing} missing");
        let wanted: Vec<u32> = sel.wanted.iter().map(|w| w.node).collect();
        assert_eq!(wanted, [missing as u32]);
        let mut touched = sel.touched.clone();
        touched.sort_unstable();
        let mut expect: Vec<u32> = std::iter::once(0)
            .chain(
                kids.iter()
                    .copied()
                    .filter(|&c| c != missing)
                    .map(|c| c as u32),
            )
            .collect();
        expect.sort_unstable();
        assert_eq!(touched, expect);
    }
    // All four: they replace the root (and their own children are wanted).
    let mut resident = vec![false; nodes.len()];
    resident[0] = true;
    for &c in &kids {
        resident[c] = true;
    }
    let sel = select(&nodes, &cam, &roomy(), &resident, &[]);
    let drawn: Vec<usize> = sel.draw.iter().map(|&i| i as usize).collect();
    let mut sorted = drawn.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, kids);
    assert!(!sel.wanted.is_empty());
    // A damaged child keeps its parent drawn for good, and is never wanted.
    let mut damaged = vec![false; nodes.len()];
    damaged[kids[2]] = true;
    resident[kids[2]] = false;
    let sel = select(&nodes, &cam, &roomy(), &resident, &damaged);
    assert_eq!(sel.draw, [0]);
    assert!(sel.wanted.is_empty());
}

#[test]
fn wanted_nodes_come_in_screen_space_error_order() {
    let nodes = quadtree(4);
    // Low and off-centre: errors differ a lot between near and far nodes.
    let cam = Camera {
        eye: Vec3::new(2.0, -3.0, 3.0),
        target: Vec3::new(8.0, 8.0, 0.0),
        up: Vec3::Z,
        fov_y_deg: 60.0,
    };
    let cam = SelectCamera::new(&cam, 1.5, 600, bounds(&nodes));
    // Levels 4 (the root) and 3 resident: level-2 nodes are wanted.
    let resident: Vec<bool> = nodes.iter().map(|n| n.level >= 3).collect();
    let sel = select(&nodes, &cam, &roomy(), &resident, &[]);
    assert!(sel.wanted.len() >= 8, "{} wanted", sel.wanted.len());
    let p = parents(&nodes);
    for w in sel.wanted.windows(2) {
        assert!(
            w[0].sse_px > w[1].sse_px
                || (w[0].sse_px == w[1].sse_px && w[0].distance <= w[1].distance),
            "{:?} before {:?}",
            w[0],
            w[1]
        );
    }
    for w in &sel.wanted {
        let n = &nodes[w.node as usize];
        assert!(!resident[w.node as usize]);
        assert!(visible(&cam, n));
        // Its priority: its own error, at least its parent's.
        let parent = p[w.node as usize].unwrap();
        assert_eq!(w.sse_px, sse(&cam, n).max(sse(&cam, &nodes[parent])));
    }
    // The wanted set is not in index order here (the sort did something).
    let order: Vec<u32> = sel.wanted.iter().map(|w| w.node).collect();
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_ne!(order, sorted);
}

#[test]
fn a_deep_tree_converges_to_a_cut_at_the_threshold() {
    // A binary chain of boxes halving along x, 14 levels deep (32 767 nodes).
    let levels = 14u8;
    let mut nodes = Vec::new();
    let mut i = 0usize;
    nodes.push(SelectNode {
        level: levels,
        bounds_min: [0.0, 0.0, 0.0],
        bounds_max: [1024.0, 1.0, 1.0],
        geometric_error: 64.0,
        splat_count: 10,
        first_child: 0,
        child_count: 0,
        bytes: 560,
    });
    while i < nodes.len() {
        let n = nodes[i];
        if n.level > 0 {
            nodes[i].first_child = nodes.len() as u32;
            nodes[i].child_count = 2;
            let mid = (n.bounds_min[0] + n.bounds_max[0]) / 2.0;
            for (lo, hi) in [(n.bounds_min[0], mid), (mid, n.bounds_max[0])] {
                nodes.push(SelectNode {
                    level: n.level - 1,
                    bounds_min: [lo, 0.0, 0.0],
                    bounds_max: [hi, 1.0, 1.0],
                    geometric_error: n.geometric_error / 2.0,
                    ..n
                });
            }
        }
        i += 1;
    }
    assert_eq!(nodes.len(), (1 << (levels + 1)) - 1);
    // Close to one end, looking along the chain.
    let cam = Camera {
        eye: Vec3::new(-2.0, 0.5, 3.0),
        target: Vec3::new(40.0, 0.5, 0.5),
        up: Vec3::Z,
        fov_y_deg: 50.0,
    };
    let cam = SelectCamera::new(&cam, 1.0, 800, bounds(&nodes));
    let b = roomy();
    let (resident, sel, rounds) = select_converged(&nodes, &cam, &b);
    assert!(rounds > usize::from(levels), "{rounds} rounds");
    assert_cut(&nodes, &sel);
    assert!(
        sel.draw.iter().any(|&i| nodes[i as usize].level == 0),
        "reaches the leaves"
    );
    assert!(
        sel.draw.iter().any(|&i| nodes[i as usize].level >= 5),
        "and stays coarse far away"
    );
    for &i in &sel.draw {
        let n = &nodes[i as usize];
        assert!(n.child_count == 0 || sse(&cam, n) <= b.sse_px);
    }
    // Streaming never loads a node whose parent is not resident.
    let p = parents(&nodes);
    for (i, r) in resident.iter().enumerate() {
        if *r && let Some(j) = p[i] {
            assert!(resident[j], "node {i} resident without its parent {j}");
        }
    }
    // Fewer resident nodes than the tree: the far end stays coarse.
    assert!(resident.iter().filter(|r| **r).count() < nodes.len() / 4);
    // With a byte budget the same walk stays within it.
    let tight = Budgets {
        bytes: 200 * (560 + b.node_overhead),
        ..b
    };
    let (_, sel, _) = select_converged(&nodes, &cam, &tight);
    assert!(sel.working_set_bytes <= tight.bytes);
    assert_cut(&nodes, &sel);
}

/// A 16 × 16 grid of one-splat leaves under parents of 4 children, up to the root
/// (85 + 256 nodes... a quadtree of 341 nodes), written with the format's writer.
fn write_grid(path: &Path) {
    // Leaves in quadtree (Morton) order so that groups of 4 are squares.
    let morton = |k: usize| {
        let (mut x, mut y) = (0, 0);
        for b in 0..4 {
            x |= ((k >> (2 * b)) & 1) << b;
            y |= ((k >> (2 * b + 1)) & 1) << b;
        }
        [x as f32, y as f32, 0.0]
    };
    let centres: Vec<[f32; 3]> = (0..256).map(morton).collect();
    write_flat_tree(path, &centres, 4, 2.0);
}

#[test]
fn node_tables_from_a_written_file() {
    let (_dir, path) = octasplat_testkit::temp_path("grid.osplat");
    write_grid(&path);
    let bytes = std::fs::read(&path).unwrap();
    let file = octasplat_format::SplatFile::parse(&bytes).unwrap();
    let index = octasplat_player::lod::FileIndex::open(&path).unwrap();
    let nodes = index.select_nodes();
    assert_eq!(
        nodes,
        node_table(file.nodes(), None),
        "no attributes: records only"
    );
    assert_eq!(nodes.len(), 341);
    for (n, r) in nodes.iter().zip(file.nodes()) {
        assert_eq!(n.bytes, u64::from(r.splat_count) * 56);
        assert_eq!(n.children(), r.children());
        assert_eq!((n.level, n.geometric_error), (r.level, r.geometric_error));
    }
    // With an attribute stride the bytes grow by it, rounded to 4.
    let with = node_table(file.nodes(), Some(3));
    assert_eq!(with[0].bytes, 56 + 4);
    let (lo, hi) = index.bounds;
    let aspect = 4.0 / 3.0;
    let cam = Camera::home(lo, hi, aspect, index.up_axis);
    let cam = SelectCamera::new(&cam, aspect, 480, index.bounds);
    let b = Budgets {
        sse_px: 1.5,
        ..roomy()
    };
    let (resident, sel, rounds) = select_converged(&nodes, &cam, &b);
    assert!(rounds >= 3, "{rounds}");
    assert_cut(&nodes, &sel);
    assert!(sel.draw.len() > 16, "{} drawn", sel.draw.len());
    assert_eq!(
        select(&nodes, &cam, &b, &resident, &[]),
        sel,
        "a fixed point"
    );
    // The level cut of the plain table is the file's, at every level and above.
    for level in 0..=9 {
        let want: Vec<u32> = file.level_cut(level).iter().map(|&i| i as u32).collect();
        assert_eq!(level_cut(&nodes, level), want, "level {level}");
    }
    // A splat budget of 64 on the same file: at most 64 one-splat nodes drawn.
    let b64 = Budgets { splats: 64, ..b };
    let (_, sel, _) = select_converged(&nodes, &cam, &b64);
    assert!(
        sel.drawn_splats <= 64 && sel.drawn_splats > 16,
        "{}",
        sel.drawn_splats
    );
}

fn octaplay() -> Command {
    Command::new(env!("CARGO_BIN_EXE_octaplay"))
}

/// `octaplay FILE --dump-selection OUT ARGS`.
fn dump_selection(file: &Path, out: &Path, args: &[&str]) -> Command {
    let mut c = octaplay();
    c.arg(file).arg("--dump-selection").arg(out).args(args);
    c
}

/// Run `cmd`, which must succeed, and read the selection dump it wrote to `out`.
fn dumped(cmd: &mut Command, out: &Path) -> String {
    let run = cmd.output().unwrap();
    assert!(
        run.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::read_to_string(out).unwrap()
}

#[test]
fn dump_selection_writes_inputs_and_outputs_as_json() {
    let (dir, path) = octasplat_testkit::temp_path("grid.osplat");
    write_grid(&path);
    let out = dir.path().join("sel.json");
    let args = ["--size", "640x480", "--budget", "200", "--sse", "1.5"];
    let text = dumped(
        dump_selection(&path, &out, &args).env("WGPU_BACKEND", "none-at-all"),
        &out,
    );
    // Plain JSON, naming the nodes by index.
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["format"], "octasplat-selection");
    assert_eq!(v["version"], 1);
    assert_eq!(v["nodes"].as_array().unwrap().len(), 341);
    assert_eq!(v["budgets"]["splats"], 200);
    assert_eq!(v["camera"]["width"], 640);
    assert!(v["nodes"][0]["geometric_error"].is_number());
    assert!(v["nodes"][0]["first_child"].is_number());
    let draw = v["selection"]["draw"].as_array().unwrap();
    assert!(!draw.is_empty());
    assert!(draw.iter().all(|d| d.as_u64().is_some_and(|i| i < 341)));
    assert_eq!(v["selection"]["wanted"].as_array().unwrap().len(), 0);
    // The same as calling the function on its inputs.
    let dump: SelectionDump = serde_json::from_str(&text).unwrap();
    let mut resident = vec![false; dump.nodes.len()];
    for &i in &dump.resident {
        resident[i as usize] = true;
    }
    let direct = select(
        &dump.nodes,
        &dump.camera.select,
        &dump.budgets,
        &resident,
        &[],
    );
    assert_eq!(direct, dump.selection);
    let (res2, conv, rounds) = select_converged(&dump.nodes, &dump.camera.select, &dump.budgets);
    assert_eq!(
        (res2, conv, rounds),
        (resident, dump.selection.clone(), dump.rounds)
    );
    assert!(dump.selection.drawn_splats <= 200);
    // And to the library's dump for the same options.
    let lib = octasplat_player::select::selection_dump(
        &path,
        &octasplat_player::select::DumpOptions {
            width: 640,
            height: 480,
            world_camera: Default::default(),
            budget: Some(200),
            vram: None,
            sse_px: 1.5,
            level: None,
        },
    )
    .unwrap();
    assert_eq!(lib, dump);
    // The table is the file's.
    let bytes = std::fs::read(&path).unwrap();
    let file = octasplat_format::SplatFile::parse(&bytes).unwrap();
    assert_eq!(dump.nodes, node_table(file.nodes(), None));
    // A camera from the command line is used (world coordinates; origin 0 here).
    let out2 = dir.path().join("sel2.json");
    let args = [
        "--eye", "2,2,3", "--target", "2,2,0", "--up", "0,1,0", "--fov", "30",
    ];
    let d2: SelectionDump =
        serde_json::from_str(&dumped(&mut dump_selection(&path, &out2, &args), &out2)).unwrap();
    assert_eq!(d2.camera.eye, [2.0, 2.0, 3.0]);
    assert_eq!(d2.camera.select.fov_y_deg, 30.0);
    assert_ne!(d2.selection.draw, dump.selection.draw);
}

#[test]
fn dump_selection_refuses_bad_outputs_naming_them() {
    let (dir, path) = octasplat_testkit::temp_path("grid.osplat");
    write_grid(&path);
    let sub = dir.path().join("a_directory");
    std::fs::create_dir(&sub).unwrap();
    let missing = dir.path().join("no_such_dir").join("sel.json");
    for bad in [sub.clone(), missing.clone(), path.clone()] {
        let run = dump_selection(&path, &bad, &[]).output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{}: {err}", bad.display());
        assert!(
            err.contains(&*bad.to_string_lossy()),
            "names {}: {err}",
            bad.display()
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(sub.is_dir());
    // The input is untouched.
    octasplat_format::SplatFile::parse(&std::fs::read(&path).unwrap()).unwrap();
    // A bad input file is an error naming it, not a panic.
    let junk = dir.path().join("junk.osplat");
    std::fs::write(&junk, b"not a splat file").unwrap();
    let run = dump_selection(&junk, &dir.path().join("x.json"), &[])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("junk.osplat"), "{err}");
    assert!(!dir.path().join("x.json").exists());
}

/// The `--level` rule over `cut`, nothing damaged.
fn select_cut(
    cam: &SelectCamera,
    nodes: &[SelectNode],
    cut: &[u32],
    resident: &[bool],
) -> Selection {
    let mut out = Selection::default();
    select_cut_into(nodes, cam, cut, 4096, resident, &[], &mut out);
    out
}

#[test]
fn level_cut_is_every_node_of_the_level_under_a_coarser_parent() {
    let nodes = quadtree(4);
    for level in 0..=4u8 {
        let cut = level_cut(&nodes, level);
        assert_eq!(cut.len(), 1 << (2 * (4 - level)), "level {level}");
        assert!(cut.iter().all(|&i| nodes[i as usize].level == level));
        assert!(cut.windows(2).all(|w| w[0] < w[1]), "ascending");
    }
    assert_eq!(
        level_cut(&nodes, 7),
        [0],
        "above the root's level: the root"
    );
    // The format's rule (`SplatFile::level_cut`, compared on a written file in
    // `node_tables_from_a_written_file`): nodes of level <= L under a parent of
    // a level above L. A root of level 2 over a leaf of level 1 (node 1) and a
    // node of level 1 (node 2) over two leaves: the level-1 leaf is not in
    // level 0's cut (the baker puts every leaf at level 0).
    let q = quadtree(2);
    let node = |level: u8, first_child: u32, child_count: u16| SelectNode {
        level,
        first_child,
        child_count,
        ..q[0]
    };
    let t = vec![
        node(2, 1, 2),
        node(1, 0, 0),
        node(1, 3, 2),
        node(0, 0, 0),
        node(0, 0, 0),
    ];
    let cut = level_cut(&t, 0);
    assert_eq!(cut, [3, 4]);
    assert_eq!(level_cut(&t, 1), [1, 2]);
    assert_eq!(level_cut(&t, 2), [0]);
    let cost = level_fit(&t, &cut, 100);
    assert_eq!(cost.nodes, cut.len());
    assert_eq!(cost.splats, cut.len() as u64 * u64::from(SPLATS));
    assert_eq!(cost.data_bytes, cut.len() as u64 * u64::from(SPLATS) * 56);
    assert_eq!(cost.total_bytes(), cost.data_bytes + 100 * cut.len() as u64);
}

#[test]
fn level_policy_wants_and_draws_the_whole_cut_whatever_the_budgets() {
    let nodes = quadtree(4);
    let cut = level_cut(&nodes, 1);
    // From above the middle, low: part of the model is outside the frustum.
    let cam = view(&nodes, 4.0, 4.0, 3.0);
    let tiny = Budgets {
        splats: 1,
        bytes: 1,
        node_overhead: 4096,
        sse_px: 1e9,
    };
    // Nothing resident: every node of the cut is wanted, in error order, none drawn.
    let mut sel = Selection::default();
    select_policy_into(
        &nodes,
        &cam,
        &tiny,
        Policy::Level { level: 1 },
        &[],
        &[],
        &mut sel,
    );
    let mut wanted: Vec<u32> = sel.wanted.iter().map(|w| w.node).collect();
    assert!(
        sel.wanted.windows(2).all(|w| w[0].sse_px > w[1].sse_px
            || (w[0].sse_px == w[1].sse_px && w[0].distance <= w[1].distance)),
        "{:?}",
        sel.wanted
    );
    for w in &sel.wanted {
        assert_eq!(w.sse_px, sse(&cam, &nodes[w.node as usize]));
    }
    wanted.sort_unstable();
    assert_eq!(wanted, cut, "the splat and byte budgets drop nothing");
    assert!(sel.draw.is_empty() && sel.touched.is_empty());
    let invisible = cut
        .iter()
        .filter(|&&i| !visible(&cam, &nodes[i as usize]))
        .count();
    assert!(invisible > 0 && invisible < cut.len(), "{invisible}");
    assert_eq!(sel.culled_nodes, invisible);
    assert_eq!(
        sel.working_set_bytes,
        level_fit(&nodes, &cut, 4096).total_bytes()
    );
    // Half resident: those are drawn where visible, in ascending (file) order,
    // and the rest still wanted; nothing of another level is ever drawn.
    let mut resident = vec![false; nodes.len()];
    for &i in cut.iter().step_by(2) {
        resident[i as usize] = true;
    }
    let sel = select_cut(&cam, &nodes, &cut, &resident);
    let expect: Vec<u32> = cut
        .iter()
        .copied()
        .filter(|&i| resident[i as usize] && visible(&cam, &nodes[i as usize]))
        .collect();
    assert_eq!(sel.draw, expect);
    assert!(!expect.is_empty());
    assert_eq!(sel.wanted.len(), cut.len() / 2);
    let touched: Vec<u32> = cut.iter().copied().step_by(2).collect();
    assert_eq!(
        sel.touched, touched,
        "resident nodes of the cut are kept, culled or not"
    );
    // Converged: the whole cut resident, the visible part drawn; the budgets
    // policy with the same budgets draws the root alone.
    let (res, sel, rounds) =
        select_converged_policy(&nodes, &cam, &tiny, Policy::Level { level: 1 });
    assert_eq!(rounds, 2);
    let on: Vec<u32> = (0..nodes.len() as u32)
        .filter(|&i| res[i as usize])
        .collect();
    assert_eq!(on, cut);
    assert_eq!(sel.draw.len(), cut.len() - invisible);
    assert_cut(&nodes, &sel);
    let (_, by_budget, _) = select_converged(&nodes, &cam, &tiny);
    assert_eq!(by_budget.draw, [0]);
}

#[test]
fn level_policy_draws_the_nearest_intact_ancestor_of_a_damaged_node() {
    let nodes = quadtree(3);
    let cut = level_cut(&nodes, 0);
    let p = parents(&nodes);
    let victim = cut[5];
    let parent = p[victim as usize].unwrap() as u32;
    let mut damaged = vec![false; nodes.len()];
    damaged[victim as usize] = true;
    let intact = intact_cut(&nodes, &cut, &damaged);
    // The parent stands in for its four children, the damaged one among them.
    let siblings: Vec<u32> = nodes[parent as usize]
        .children()
        .map(|c| c as u32)
        .collect();
    assert!(intact.contains(&parent));
    assert!(siblings.iter().all(|c| !intact.contains(c)));
    assert_eq!(intact.len(), cut.len() - 4 + 1);
    let mut sel = Selection::default();
    let cam = view(&nodes, 8.0, 8.0, 40.0);
    select_cut_into(&nodes, &cam, &cut, 0, &all(nodes.len()), &damaged, &mut sel);
    assert_eq!(sel.draw, intact, "all visible from afar");
    assert_cut(&nodes, &sel);
    // The parent damaged too: the grandparent stands in, for all of its leaves.
    damaged[parent as usize] = true;
    let grand = p[parent as usize].unwrap() as u32;
    let intact = intact_cut(&nodes, &cut, &damaged);
    assert!(intact.contains(&grand) && !intact.contains(&parent));
    assert_eq!(intact.len(), cut.len() - 16 + 1);
    // Not resident: the stand-in is wanted, the damaged never.
    select_cut_into(&nodes, &cam, &cut, 0, &[], &damaged, &mut sel);
    let wanted: Vec<u32> = sel.wanted.iter().map(|w| w.node).collect();
    assert!(wanted.contains(&grand));
    assert!(!wanted.contains(&victim) && !wanted.contains(&parent));
}

#[test]
fn level_vram_refuses_a_cut_that_does_not_fit_naming_the_figures() {
    use octasplat_player::lod::{DEFAULT_CUT_OVERHEAD_CAP, level_vram};
    let nodes = quadtree(3);
    let cut = level_cut(&nodes, 0);
    let need = level_fit(&nodes, &cut, 4096).total_bytes();
    let f = Path::new("q.osplat");
    assert_eq!(
        level_vram(&nodes, &cut, 0, 4096, Some(need), f).unwrap(),
        need
    );
    assert_eq!(
        level_vram(&nodes, &cut, 0, 4096, None, f).unwrap(),
        need,
        "default: what it needs"
    );
    let e = level_vram(&nodes, &cut, 0, 4096, Some(need - 1), f).unwrap_err();
    assert_eq!(
        (e.nodes, e.splats, e.vram, e.default_vram),
        (64, 6400, need - 1, false)
    );
    assert_eq!(e.needed_bytes(), need);
    let m = e.to_string();
    assert!(
        m.contains("q.osplat")
            && m.contains("level 0 is 64 nodes of 6400 splats")
            && m.contains("--vram"),
        "{m}"
    );
    // Without --vram, a per-node overhead past 1 GiB is refused.
    let huge = DEFAULT_CUT_OVERHEAD_CAP / 64 + 1;
    let e = level_vram(&nodes, &cut, 0, huge, None, f).unwrap_err();
    assert!(
        e.default_vram && e.to_string().contains("default for --level"),
        "{e}"
    );
}

#[test]
fn dump_selection_of_a_level_is_its_cut() {
    let (dir, path) = octasplat_testkit::temp_path("grid.osplat");
    write_grid(&path);
    let out = dir.path().join("level.json");
    let args = [
        "--level", "2", "--eye", "8,8,40", "--target", "8,8,0", "--up", "0,1,0",
    ];
    let text = dumped(
        dump_selection(&path, &out, &args).env("WGPU_BACKEND", "none-at-all"),
        &out,
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        v["policy"],
        serde_json::json!({"kind": "level", "level": 2})
    );
    let dump: SelectionDump = serde_json::from_str(&text).unwrap();
    let cut = level_cut(&dump.nodes, 2);
    assert_eq!(cut.len(), 16);
    assert_eq!(dump.resident, cut);
    assert_eq!(dump.selection.draw, cut, "the whole grid in view");
    assert_eq!(
        dump.budgets.bytes,
        level_fit(&dump.nodes, &cut, dump.budgets.node_overhead).total_bytes()
    );
    // A dump without `policy` (written before it existed) reads as the budgets policy.
    let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
    old.as_object_mut().unwrap().remove("policy");
    let old: SelectionDump = serde_json::from_value(old).unwrap();
    assert_eq!(old.policy, Policy::Budgets);
    // --budget and --sse with --level are refused by the command line, naming them.
    for extra in [["--budget", "100"], ["--sse", "3"]] {
        let run = dump_selection(&path, &dir.path().join("x.json"), &["--level", "2"])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{err}");
        assert!(err.contains(extra[0]) && err.contains("--level"), "{err}");
    }
    // A --vram too small for the cut: the error names the figures.
    let args = ["--level", "0", "--vram", "100K"];
    let run = dump_selection(&path, &dir.path().join("y.json"), &args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("grid.osplat")
            && err.contains("level 0 is 256 nodes")
            && err.contains("--vram"),
        "{err}"
    );
    assert!(!dir.path().join("y.json").exists());
}
