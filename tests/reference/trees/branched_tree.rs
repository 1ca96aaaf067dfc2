// A branched tree: a torso on a horizontal slider, turned by three relative
// angles (about N.x, then its y, then its z), with two arms branching off it at
// two different shoulder points. Left arm: upper arm and forearm (rigid
// bodies) and a point-mass hand. Right arm: upper arm, forearm and hand (rigid
// bodies). A spring joins the two hands; a damper on the slider; gravity.
fn branched_tree() {
    let x = coordinate(0.2, 0.15); // slider
    let t1 = coordinate(0.15, -0.1); // torso about N.x
    let t2 = coordinate(-0.1, 0.2); // torso about T1.y
    let t3 = coordinate(0.3, 0.05); // torso about T2.z
    let a1 = coordinate(0.5, -0.2); // left shoulder about T.x
    let a2 = coordinate(-0.6, 0.3); // left elbow about LU.y
    let b1 = coordinate(-0.4, 0.1); // right shoulder about T.y
    let b2 = coordinate(0.35, -0.25); // right elbow about RU.x
    let b3 = coordinate(0.8, 0.4); // right wrist about RF.z

    let mc = parameter(3.0); // slider carriage mass
    let c = parameter(0.4); // slider damping
    let mT = parameter(8.0); // torso
    let hT = parameter(0.3); // torso mass centre above the slider
    let ITxx = parameter(0.35);
    let ITyy = parameter(0.3);
    let ITzz = parameter(0.12);
    let ITxy = parameter(0.01);
    let ITyz = parameter(-0.015);
    let ITzx = parameter(0.02);
    let hL = parameter(0.5); // left shoulder height
    let wL = parameter(0.2); // left shoulder offset along T.y
    let hR = parameter(0.45); // right shoulder height
    let wR = parameter(0.22); // right shoulder offset along -T.y
    let lLU = parameter(0.3); // left upper arm
    let mLU = parameter(2.0);
    let ILUx = parameter(0.015);
    let ILUy = parameter(0.014);
    let ILUz = parameter(0.003);
    let lLF = parameter(0.27); // left forearm
    let mLF = parameter(1.2);
    let ILFx = parameter(0.008);
    let ILFy = parameter(0.0075);
    let ILFz = parameter(0.0015);
    let mLH = parameter(0.4); // left hand, a point mass at the forearm's end
    let lRU = parameter(0.31); // right upper arm
    let mRU = parameter(2.1);
    let IRUx = parameter(0.016);
    let IRUy = parameter(0.015);
    let IRUz = parameter(0.0032);
    let lRF = parameter(0.26); // right forearm
    let mRF = parameter(1.1);
    let IRFx = parameter(0.007);
    let IRFy = parameter(0.0068);
    let IRFz = parameter(0.0014);
    let lRH = parameter(0.1); // right hand, sticking out along RH.x
    let mRH = parameter(0.45);
    let IRHx = parameter(0.0004);
    let IRHy = parameter(0.0009);
    let IRHz = parameter(0.001);
    let g = parameter(9.81);
    let k = parameter(25.0); // spring between the hands
    let L0 = parameter(0.35);

    let N = ReferenceFrame::inertial();
    let T1 = N.orient_axis(N.x, t1);
    let T2 = T1.orient_axis(T1.y, t2);
    let T = T2.orient_axis(T2.z, t3);
    let LU = T.orient_axis(T.x, a1);
    let LF = LU.orient_axis(LU.y, a2);
    let RU = T.orient_axis(T.y, b1);
    let RF = RU.orient_axis(RU.x, b2);
    let RH = RF.orient_axis(RF.z, b3);

    let O = Point::fixed();
    let C = O.locate(x * N.x); // the slider: a translational joint
    particle(C, mc);
    linear_damper(c, x);

    let GT = C.locate(hT * T.z);
    rigid_body(GT, T, mT, inertia(T, ITxx, ITyy, ITzz, ITxy, ITyz, ITzx));

    // left arm
    let SL = C.locate(hL * T.z + wL * T.y);
    let GLU = SL.locate(-lLU / 2 * LU.z);
    let EL = SL.locate(-lLU * LU.z);
    let GLF = EL.locate(-lLF / 2 * LF.z);
    let HL = EL.locate(-lLF * LF.z);
    rigid_body(GLU, LU, mLU, inertia(LU, ILUx, ILUy, ILUz));
    rigid_body(GLF, LF, mLF, inertia(LF, ILFx, ILFy, ILFz));
    particle(HL, mLH);

    // right arm
    let SR = C.locate(hR * T.z - wR * T.y);
    let GRU = SR.locate(-lRU / 2 * RU.z);
    let ER = SR.locate(-lRU * RU.z);
    let GRF = ER.locate(-lRF / 2 * RF.z);
    let WR = ER.locate(-lRF * RF.z);
    let GRH = WR.locate(lRH / 2 * RH.x);
    let HR = WR.locate(lRH * RH.x);
    rigid_body(GRU, RU, mRU, inertia(RU, IRUx, IRUy, IRUz));
    rigid_body(GRF, RF, mRF, inertia(RF, IRFx, IRFy, IRFz));
    rigid_body(GRH, RH, mRH, inertia(RH, IRHx, IRHy, IRHz));

    gravity(-g * N.z);

    let L = HR.pos_from(HL).magnitude();
    linear_spring(k, L, L0);

    output(L);
    output("torso_height", GT.pos_from(O).dot(N.z));
}
