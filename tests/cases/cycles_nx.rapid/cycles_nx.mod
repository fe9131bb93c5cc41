MODULE cycles_nx
  ! postproc 0.1.0 - ABB RAPID (IRC5/OmniCore)
  ! source: cycles_nx.cls (part cycles_nx)
  ! robot: ABB IRB 6640-235/2.55, cell: irb6640_spindle.toml, tool: spindle
  ! stiffness index: xiong, objective: sum, kappa min 0.119 mean 0.123 N/um
  ! motions: 23 in 5 segments, 1 operation(s), 2 added moves
  ! each motion: n=CL index line=CL source line g=gamma deg k=stiffness N/um
  ! motion check: path deviation max 0.000 mm, joint-move clearance min 10.0 mm, 0 reconfigurations, cycle ~64 s
  ! ConfL On: the controller checks the confdata of every MoveL and stops the
  ! program where the robot cannot reach a target in the planned configuration
  ! geometry of ABB IRB 6640-235/2.55 NOT verified: if it differs from the real robot,
  ! the controller stops at the first MoveL whose configuration does not match

  ! tool 1: spindle (flange_T_tcp from the cell)
  PERS tooldata cycles_nx_tool:=[TRUE,[[250.000,0.000,200.000],[0.707107,0.000000,0.707107,0.000000]],[62.000,[110.000,0.000,150.000],[1,0,0,0],0,0,0]];
  ! work objects: uframe = world_T_base * base_T_mcs of each operation (robot base: the cell's [robot_base])
  TASK PERS wobjdata cycles_nx_wobj1:=[FALSE,TRUE,"",[[1300.000,-100.000,200.000],[1.000000,0.000000,0.000000,0.000000]],[[0,0,0],[1,0,0,0]]];
  CONST speeddata cycles_nx_vRapid:=[500.000,500.0,5000,1000];
  CONST speeddata cycles_nx_v1:=[4.167,500.0,5000,1000];
  CONST speeddata cycles_nx_v2:=[3.333,500.0,5000,1000];
  CONST speeddata cycles_nx_v3:=[2.500,500.0,5000,1000];
  CONST zonedata cycles_nx_zCut:=[FALSE,0.500,0.750,0.750,0.075,0.750,0.075];

  PROC main()
    ! program cycles_nx starts
    ConfJ\On;
    ConfL\On;
    ! CL line 2: TLDATA/DRILL,6.0000,118.0000,60.0000,0.0000
    ! TOOL CHANGE T2 ADJUST 2 (CL line 3): change the tool before continuing
    ! SPINDLE 2500 RPM CLW (CL line 4)
    ! operation 1: SPOT_AND_DEEP (tool DRILL_D6)
    MoveAbsJ [[0.0000,0.0000,0.0000,0.0000,60.0000,0.0000],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]\NoEOffs,cycles_nx_vRapid,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! home (start) before n=1 line=6 [PTP]
    MoveAbsJ [[160.5905,-61.9881,-151.3431,-109.2306,116.6029,-127.9183],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]\NoEOffs,cycles_nx_vRapid,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=1 line=6 g=-103.0 k=0.130
    ! CL: NX: FEDTO is the bottom's offset from the GOTO point; 0: the point is the bottom
    ! CL line 8: CYCLE/DRILL,RAPTO,3.0000,FEDTO,0.0000,MMPM,250.0000
    MoveL [[10.000,0.000,-1.000],[0.000000,0.754710,-0.656059,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_vRapid,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=2 line=9 g=-98.0 k=0.124
    MoveL [[10.000,0.000,-4.000],[0.000000,0.754710,-0.656059,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v1,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=3 line=9 g=-98.0 k=0.124
    MoveL [[10.000,0.000,-1.000],[0.000000,0.754710,-0.656059,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v1,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=4 line=9 g=-98.0 k=0.124
    ! CL line 10: CYCLE/OFF
    ! CL line 11: CYCLE/DRILL,RAPTO,2.0000,FEDTO,-8.0000,RTRCTO,10.0000,DWELL,0.5000,MMPM,200.0000
    MoveL [[20.000,0.000,2.000],[0.000000,0.748956,-0.662620,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_vRapid,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=5 line=12 g=-97.0 k=0.123
    MoveL [[20.000,0.000,-8.000],[0.000000,0.743145,-0.669131,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v2,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=6 line=12 g=-96.0 k=0.122
    WaitTime \InPos, 0.500; ! dwell (CL line 12)
    MoveL [[20.000,0.000,10.000],[0.000000,0.754710,-0.656059,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v2,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=7 line=12 g=-98.0 k=0.125
    ! CL line 13: CYCLE/OFF
    ! CL line 14: CYCLE/DRILL,DEEP,RAPTO,3.0000,FEDTO,-12.0000,STEP,5.0000,RTRCTO,AUTO,MMPM,150.0000
    MoveL [[30.000,0.000,3.000],[0.000000,0.743145,-0.669131,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_vRapid,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=8 line=15 g=-96.0 k=0.123
    MoveL [[30.000,0.000,-5.000],[0.000000,0.737277,-0.675590,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=9 line=15 g=-95.0 k=0.121
    MoveL [[30.000,0.000,3.000],[0.000000,0.743145,-0.669131,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=10 line=15 g=-96.0 k=0.123
    MoveL [[30.000,0.000,-5.000],[0.000000,0.737277,-0.675590,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=11 line=15 g=-95.0 k=0.121
    MoveL [[30.000,0.000,-10.000],[0.000000,0.731354,-0.681998,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=12 line=15 g=-94.0 k=0.120
    MoveL [[30.000,0.000,3.000],[0.000000,0.743145,-0.669131,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=13 line=15 g=-96.0 k=0.123
    MoveL [[30.000,0.000,-10.000],[0.000000,0.731354,-0.681998,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=14 line=15 g=-94.0 k=0.120
    MoveL [[30.000,0.000,-12.000],[0.000000,0.731354,-0.681998,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=15 line=15 g=-94.0 k=0.120
    MoveL [[30.000,0.000,3.000],[0.000000,0.743145,-0.669131,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=16 line=15 g=-96.0 k=0.123
    ! CL line 16: CYCLE/OFF
    ! CL line 17: CYCLE/DRILL,BRKCHP,RAPTO,3.0000,FEDTO,-6.0000,STEP,3.0000,MMPM,150.0000
    MoveL [[40.000,0.000,3.000],[0.000000,0.737277,-0.675590,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_vRapid,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=17 line=18 g=-95.0 k=0.122
    MoveL [[40.000,0.000,-3.000],[0.000000,0.731354,-0.681998,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=18 line=18 g=-94.0 k=0.120
    MoveL [[40.000,0.000,3.000],[0.000000,0.737277,-0.675590,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=19 line=18 g=-95.0 k=0.122
    MoveL [[40.000,0.000,-3.000],[0.000000,0.731354,-0.681998,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,cycles_nx_zCut,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=20 line=18 g=-94.0 k=0.120
    MoveL [[40.000,0.000,-6.000],[0.000000,0.725374,-0.688355,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=21 line=18 g=-93.0 k=0.119
    MoveL [[40.000,0.000,3.000],[0.000000,0.737277,-0.675590,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_v3,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=22 line=18 g=-95.0 k=0.122
    ! CL line 19: CYCLE/OFF
    MoveL [[40.000,0.000,40.000],[0.000000,0.766044,-0.642788,0.000000],[1,-2,-2,6],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]],cycles_nx_vRapid,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! n=23 line=21 g=-100.0 k=0.128
    MoveAbsJ [[0.0000,0.0000,0.0000,0.0000,60.0000,0.0000],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]\NoEOffs,cycles_nx_vRapid,fine,cycles_nx_tool\WObj:=cycles_nx_wobj1; ! home (end) after the last motion [PTP]
    ! program cycles_nx ends
  ENDPROC
ENDMODULE
