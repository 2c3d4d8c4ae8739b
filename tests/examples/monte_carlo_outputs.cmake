# cmake -P helper of tests/examples/monte_carlo.cmake.
#   -DMODE=run       -DEXE=monte_carlo -DDIR=out : fresh DIR, the short --check run
#   -DMODE=files     -DDIR=out -DPNG=ON|OFF      : the CSV (and PNG) files exist
#   -DMODE=threads   -DEXE=monte_carlo -DDIR=tmp : same CSVs with 1 and 3 threads
#   -DMODE=bad_flags -DEXE=monte_carlo -DDIR=tmp : bad command lines exit with 2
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

if(MODE STREQUAL "run")
  file(REMOVE_RECURSE ${DIR})
  execute_process(COMMAND ${EXE} --check --trials=500 --sigmas=0.01,0.05,0.2
                          --threads=2 --output_dir=${DIR}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "monte_carlo --check exited with ${rc}")
  endif()
elseif(MODE STREQUAL "files")
  set(files monte_carlo_fig3.csv monte_carlo_fig4.csv)
  if(PNG)
    list(APPEND files monte_carlo_fig3.png monte_carlo_fig4.png)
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
  # Three data rows (one per sigma) in each CSV file.
  foreach(f monte_carlo_fig3.csv monte_carlo_fig4.csv)
    file(STRINGS ${DIR}/${f} rows REGEX "^[0-9]")
    list(LENGTH rows n)
    if(NOT n EQUAL 3)
      message(FATAL_ERROR "${DIR}/${f}: ${n} data rows, expected 3")
    endif()
  endforeach()
elseif(MODE STREQUAL "threads")
  file(REMOVE_RECURSE ${DIR})
  foreach(k 1 3)
    run_checked(0 ${EXE} --trials=40 --sigmas=0.05,0.3 --threads=${k}
                --no_plots --output_dir=${DIR}/t${k})
  endforeach()
  foreach(f monte_carlo_fig3.csv monte_carlo_fig4.csv)
    execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files
                            ${DIR}/t1/${f} ${DIR}/t3/${f}
                    RESULT_VARIABLE differ)
    if(NOT differ EQUAL 0)
      message(FATAL_ERROR "${f} differs between --threads=1 and --threads=3")
    endif()
  endforeach()
elseif(MODE STREQUAL "bad_flags")
  foreach(bad --trials=0 --threads=0 --sigmas=0.01,abc --sigmas=-1
          --sigmas= --no_such_flag --trials=x positional)
    run_checked(2 ${EXE} ${bad} --no_plots --output_dir=${DIR})
  endforeach()
else()
  message(FATAL_ERROR "unknown MODE=${MODE}")
endif()
