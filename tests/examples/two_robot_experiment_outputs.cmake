# cmake -P helper of tests/examples/two_robot_experiment.cmake.
#   -DMODE=run       -DEXE=two_robot_experiment -DDIR=out : fresh DIR, the
#                                                   short --check run
#   -DMODE=files     -DDIR=out -DPNG=ON|OFF       : the CSV (and PNG) files exist
#   -DMODE=threads   -DEXE=two_robot_experiment -DDIR=tmp : same CSVs with 1
#                                                   and 3 threads
#   -DMODE=bad_flags -DEXE=two_robot_experiment -DDIR=tmp : bad command lines
#                                                   exit with 2
cmake_minimum_required(VERSION 3.16)

function(run_checked expected)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc STREQUAL "${expected}")
    message(FATAL_ERROR "${ARGN}\nexited with ${rc}, expected ${expected}\n"
                        "stdout:\n${out}\nstderr:\n${err}")
  endif()
  message(STATUS "${ARGN}: exit ${rc}")
endfunction()

set(_csvs two_robot_fig5b.csv two_robot_fig5a_trajectories.csv
    two_robot_fig5a_measurements.csv two_robot_fig5a_frames.csv
    two_robot_fig5a_ellipse.csv two_robot_fig5a_area.csv)

if(MODE STREQUAL "run")
  file(REMOVE_RECURSE ${DIR})
  execute_process(COMMAND ${EXE} --check --trials=200 --threads=2
                          --output_dir=${DIR}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "two_robot_experiment --check exited with ${rc}")
  endif()
elseif(MODE STREQUAL "files")
  set(files ${_csvs})
  if(PNG)
    list(APPEND files two_robot_fig5a.png two_robot_fig5b.png)
  endif()
  foreach(f ${files})
    if(NOT EXISTS ${DIR}/${f})
      message(FATAL_ERROR "${DIR}/${f} is missing")
    endif()
    file(SIZE ${DIR}/${f} size)
    if(size EQUAL 0)
      message(FATAL_ERROR "${DIR}/${f} is empty")
    endif()
    message(STATUS "${DIR}/${f}: ${size} bytes")
  endforeach()
  # Four data rows (N = 4..7) in the Fig. 5b file, seven measurements and
  # three frames in the Fig. 5a files.
  foreach(pair two_robot_fig5b.csv:4 two_robot_fig5a_measurements.csv:7
          two_robot_fig5a_frames.csv:3)
    string(REPLACE ":" ";" pair ${pair})
    list(GET pair 0 f)
    list(GET pair 1 expected)
    file(STRINGS ${DIR}/${f} rows REGEX "^[0-9]")
    list(LENGTH rows n)
    if(NOT n EQUAL expected)
      message(FATAL_ERROR "${DIR}/${f}: ${n} data rows, expected ${expected}")
    endif()
  endforeach()
elseif(MODE STREQUAL "threads")
  file(REMOVE_RECURSE ${DIR})
  foreach(k 1 3)
    run_checked(0 ${EXE} --trials=30 --threads=${k} --no_plots
                --output_dir=${DIR}/t${k})
  endforeach()
  foreach(f ${_csvs})
    execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files
                            ${DIR}/t1/${f} ${DIR}/t3/${f}
                    RESULT_VARIABLE differ)
    if(NOT differ EQUAL 0)
      message(FATAL_ERROR "${f} differs between --threads=1 and --threads=3")
    endif()
  endforeach()
elseif(MODE STREQUAL "bad_flags")
  foreach(bad --trials=0 --threads=0 --min_measurements=2
          --max_measurements=3 --range_sigma=0 --range_sigma=abc
          --wheel_velocity_sigma=-1 --no_such_flag --trials=x positional)
    run_checked(2 ${EXE} ${bad} --no_plots --output_dir=${DIR})
  endforeach()
else()
  message(FATAL_ERROR "unknown MODE=${MODE}")
endif()
