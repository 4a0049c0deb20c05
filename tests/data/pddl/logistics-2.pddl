; Two cities; p1 goes from a downtown location of city 1 to one of city 2,
; p2 stays within city 2. Optimal length 11.
(define (problem logistics-2)
  (:domain logistics)
  (:objects c1 c2 - city
            l1 l2 - location
            a1 a2 - airport
            t1 t2 - truck
            plane - airplane
            p1 p2 - package)
  (:init (in-city l1 c1) (in-city a1 c1) (in-city l2 c2) (in-city a2 c2)
         (at t1 l1) (at t2 a2) (at plane a1)
         (at p1 l1) (at p2 a2))
  (:goal (and (at p1 l2) (at p2 l2))))
