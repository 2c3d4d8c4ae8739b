# examples/team: team estimation over windows of a pyfg recording (e.g.
# mrclam6.pyfg.gz), against the vertex truth and chained pairwise answers.
# Included from examples/CMakeLists.txt.
if(TARGET rangepose_pyfg_io)
  add_executable(team_mrclam ${CMAKE_CURRENT_LIST_DIR}/team/team_mrclam.cc)
  target_link_libraries(team_mrclam PRIVATE rangepose_pyfg_io gflags)
endif()
