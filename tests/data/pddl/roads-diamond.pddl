; a-b-d is short in steps but long in cost (1 + 5); a-c-d costs 2 + 2.
; The optimal plan has length 2 and cost 4.
(define (problem diamond)
  (:domain roads)
  (:objects a b c d - place)
  (:init (at a) (road a b) (road b d) (road a c) (road c d)
         (= (road-length a b) 1) (= (road-length b d) 5)
         (= (road-length a c) 2) (= (road-length c d) 2)
         (= (total-cost) 0))
  (:goal (visited d))
  (:metric minimize (total-cost)))
