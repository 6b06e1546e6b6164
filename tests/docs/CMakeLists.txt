# The flags of agad and aga and the job types of `aga types` against docs/api.md, docs/service.md
# and README.md: a flag or type added without documentation, or documented without existing, fails.
if(TARGET agad)
  add_test(NAME docs_agree
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_docs_agree.py
            --agad $<TARGET_FILE:agad> --aga $<TARGET_FILE:aga> --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs_agree PROPERTIES TIMEOUT 120 LABELS docs)
endif()
